#pragma once
// Plain parameter structs of one sintering run. Built by campaign/ from the resolved study JSON
// (the one source of truth); defaults are MODEL.md section 2.
#include <string>
#include <vector>

namespace sinter {

struct Material {
  double surface_energy_J_m2 = 1.1;       // gamma_s
  double atomic_volume_m3 = 8.47e-30;     // Omega
  double dDb0_m3_s = 1.3e-8;              // delta D_b prefactor
  double Qb_J_mol = 475e3;                // activation energy of grain-boundary diffusion
  double tangential_viscosity_mu = 0.027; // dimensionless mu
  double solid_density_kg_m3 = 3980;      // only for the explicit scheme's mass scaling
  double dihedral_psi_deg = 60;           // selects the equilibrium-surface table
};

enum class ContactZ { pair_mean, global_mean, fixed };
enum class SizeMapping { overlap, paper_literal };
enum class TangentialLaw { martin, scaled_normal };
enum class ModelVariant { variable_z, constant_z8 };
// Outside a table branch's trusted range: X and Fhat linear with the end slopes (default), or
// hold_force: Fhat held at its value at the trusted end, X still linear (the neck keeps growing
// with the overlap). Most such evaluations lie below the bcc table's low end (psi60: its
// closed-pore branch, trusted from s = 1.78; the lattice is fully dense at 1.759), where no
// lattice data can exist; the two show how much the results rest on the choice
// (docs/model-choices.md, results/extrapolation/).
enum class TableExtrapolation { linear, hold_force };
// Between a lattice's closed- and open-pore branches (sc 1.71-1.72 and bcc 1.80-1.81 in psi60):
// ramp, the force and neck blended linearly across the interval between the two branches' rows
// (default since model version 5), or jump, the switch at the interval's midpoint (before).
// docs/model-choices.md says why: a jump is crossed by some contact in nearly every step of a
// disordered packing, and each crossing is an error of order dt.
enum class BranchSwitch { ramp, jump };
// For Z outside [6, 8] the blend extrapolates p6 + (p8 - p6) w with one lattice at negative
// weight (bcc for Z < 6, sc for Z > 8). open_pores (default since model version 6): that lattice
// is read on its open-pore branch (extended linearly past its data), because the difference
// p8 - p6 would otherwise carry one lattice's pore closure into the trend with its sign
// reversed: at psi60, bcc's closed branch makes Fhat < 0 (a repulsion) for Z <= 5 below s = 1.80.
// switched: that lattice switches to its closed-pore branch like the other (model version 5).
enum class ZExtrapolationBranch { open_pores, switched };

struct ModelOptions {
  ModelVariant variant = ModelVariant::variable_z;
  ContactZ contact_z = ContactZ::pair_mean;  // constant_z8 forces fixed with z_fixed = 8
  double z_fixed = 8;
  SizeMapping size_mapping = SizeMapping::overlap;
  TangentialLaw tangential_law = TangentialLaw::martin;
  double contact_eta = 1.008;                // contact when r_ij < eta (r_i + r_j)
  std::string table_path;                    // empty: the shipped psi60 table
  TableExtrapolation table_extrapolation = TableExtrapolation::linear;
  BranchSwitch branch_switch = BranchSwitch::ramp;
  ZExtrapolationBranch z_extrapolation_branch = ZExtrapolationBranch::open_pores;
};

// One piece of a temperature program: a ramp at rate_K_s up to target_K, or a hold of
// duration_s (infinite when <= 0 and last).
struct TemperatureSegment {
  enum Kind { ramp, hold } kind = hold;
  double rate_K_s = 0;
  double target_K = 0;
  double duration_s = 0;
};

struct TemperatureProgramSpec {
  double start_K = 1150 + 273.15;
  std::vector<TemperatureSegment> segments{
      {TemperatureSegment::ramp, 25.0 / 60.0, 1350 + 273.15, 0},
      {TemperatureSegment::hold, 0, 0, 0}};
};

enum class Integrator { euler, heun };
// error: Heun's step set by its embedded Euler estimate of the local error; strain: the step
// that moves the fastest contact by max_step_strain R* (sessions 1-4).
enum class StepControl { error, strain };
// CG preconditioner: the 6x6 diagonal blocks (matrix-free, the reference), their diagonal, or a
// sparse Cholesky factor of the particle block reused over steps (quasi_static.hpp).
// incomplete_cholesky: block incomplete factorisation K ~ (D~ + L) D~^-1 (D~ + L^T) on the
// contact pattern (L: K's strict lower particle blocks, D~: the modified 6x6 diagonal), over
// fixed particle ranges (the same preconditioner for any thread count).
enum class Preconditioner { block_jacobi, jacobi, cholesky, incomplete_cholesky };

// Start-of-step rates under error control: solved at the start state, or the last step's
// predictor rates (solved at the Euler-predicted state, O(dt^2) from the start state: Heun stays
// second order) and one solve per step instead of two.
enum class StartRates { solved, predicted };

// The contacts error control measures: not_held, all but those below the law's hold point
// (s < 1.5: no neck left, the law held, a pair sunk into each other; default since model
// version 5), or all (before). A sunk pair near coincident centres, where the force's direction
// flips, set the step of constant-Z = 8 log-normal runs in their last quarter (docs/benchmarks.md
// §23).
enum class ErrorContacts { not_held, all };

struct QuasiStaticOptions {
  StepControl step_control = StepControl::error;
  // error: accept a step when its local error (Heun - Euler: the RMS over contacts of the
  // change of the centre distance over R*, or twice the box strain, the larger) <= this.
  double error_tolerance = 3e-4;
  double max_step_strain = 8e-3;      // strain: the step (unused by error)
  // Cap on the temperature change per step (<= 0: none). Error control sees the temperature's
  // effect on the rates; the strain step needs the cap (2 K there in sessions 2-4).
  double max_dT_per_step_K = 0;
  double cg_tolerance = 1e-3;         // relative residual (results/cg-tolerance: 1e-3 keeps 3e-4)
  int cg_max_iterations = 10000;   // floppy Z0 = 4 packings need thousands at first
  // Of the mean eta_n, on every degree of freedom. At 1e-9 CG stalls near residual 6e-6 on
  // Z0 = 4 packings of 3,000 particles (mechanisms resisted by the drag alone); 1e-6 changes the
  // density curve there by < 1e-10 and cuts the first solve from 9,300 to 2,500 iterations.
  double background_drag = 1e-6;
  // Of the mean eta_n times r_i^2, on the rotations (which get the larger of this and
  // background_drag). The network's rolling mechanisms (no contact resists rolling) are
  // resisted by the drag alone; 1e-4 cuts the log-normal Z0 = 4 CG work by a fifth and biases
  // nothing measurably but the first 0.005 of densification (Z -0.008 +- 0.003 at density 0.57;
  // results/drag/README.md). Model version 7; before it the rotations had background_drag.
  double rotational_drag = 1e-4;
  Integrator integrator = Integrator::heun;
  double max_dt_s = 60.0;             // absolute cap (a packing with no contact has no rate)
  Preconditioner preconditioner = Preconditioner::block_jacobi;
  StartRates start_rates = StartRates::solved;
  ErrorContacts error_contacts = ErrorContacts::not_held;
};

// Explicit scheme (MODEL.md section 7, "Newton's equations"): velocity Verlet with scaled masses.
enum class MassScaling { adaptive, density };

struct ExplicitOptions {
  // adaptive: m_i = mass_scale dt tr(A_i), I_i = mass_scale dt tr(C_i) from the particle's diagonal
  // damping blocks (translation A, rotation C), box mass mass_scale dt K_box: stable for
  // mass_scale >= 3 by the bound lambda_max(M^-1 K) <= 6 / (mass_scale dt) (docs/model-choices.md).
  // density: m_i = mass_scale rho_solid V_i, I_i = 0.4 m_i r_i^2 (the paper's mass scaling).
  MassScaling mass_scaling = MassScaling::adaptive;
  double mass_scale = 4;
  double max_step_strain = 1e-3;    // adaptive dt, as in the quasi-static scheme
  double fixed_dt_s = 0;            // > 0: fixed step instead
  double max_dT_per_step_K = 2.0;
  double max_dt_s = 60.0;
  double background_drag = 1e-9;
  double inertia_ratio_limit = 100;  // |M dq/dt| / |b| above this: "diverged" (~1 on the first
                                     // step from rest, up to ~20 in stable transients, << 1 once
                                     // the velocities have relaxed)
};

struct StopCriteria {
  double density = 0.90;              // stop when reached (<= 0: off)
  double time_s = 0;                  // stop at this time (<= 0: off)
  long steps = 0;                     // stop after this many steps (<= 0: off)
};

struct OutputOptions {
  double every_density = 0.002;       // sample when density rose by this much
  double every_time_s = 60;           // ... or this much time passed
  // Fine sampling at the start (0: off): while the density is below its initial value plus
  // early_window_density, a sample whenever it rose by early_every_density, and no step longer
  // than that in density, so that an early transient of Z (the paper's claim (d)) is resolved.
  double early_every_density = 0;
  double early_window_density = 0.01;
};

struct SimulationParams {
  Material material;
  ModelOptions model;
  TemperatureProgramSpec temperature;
  std::string scheme = "quasi_static";
  QuasiStaticOptions quasi_static;
  ExplicitOptions explicit_scheme;  // JSON key "explicit"
  double applied_pressure_Pa = 0;
  StopCriteria stop;
  OutputOptions output;
  int threads = 1;
  double neighbor_skin_fraction = 0.05;  // Verlet skin, in units of the largest radius
  int sort_every_rebuilds = 20;          // spatial (cell-order) sort of particles
};

}  // namespace sinter
