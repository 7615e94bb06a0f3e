#include "sinter/simulation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <mutex>

#include "sinter/binary_io.hpp"
#include "sinter/cholesky_preconditioner.hpp"
#include "sinter/contact_law.hpp"
#include "sinter/neighbor_list.hpp"
#include "sinter/quasi_static.hpp"
#include "sinter/tables.hpp"
#include "sinter/temperature.hpp"

namespace sinter {

std::string to_string(Failure f) {
  switch (f) {
    case Failure::none: return "none";
    case Failure::diverged: return "diverged";
    case Failure::singular: return "singular";
    case Failure::non_finite: return "non_finite";
    case Failure::step_underflow: return "step_underflow";
    case Failure::solver_stalled: return "solver_stalled";
  }
  return "unknown";
}

namespace {

constexpr std::uint64_t kCheckpointMagic = 0x54504b4352544e53ull;  // "SNTRCKPT"
constexpr std::uint32_t kCheckpointVersion = 2;  // 2: error control and solver counters
const double kNaN = std::numeric_limits<double>::quiet_NaN();

// Fingerprint of the parameters a checkpoint must be continued with. Thread count, stop criteria
// and output cadence may change between the interrupted and the continued run.
std::string params_fingerprint(const SimulationParams& p) {
  ByteWriter w;
  const Material& m = p.material;
  for (double v : {m.surface_energy_J_m2, m.atomic_volume_m3, m.dDb0_m3_s, m.Qb_J_mol,
                   m.tangential_viscosity_mu, m.solid_density_kg_m3, m.dihedral_psi_deg})
    w.put(v);
  const ModelOptions& o = p.model;
  w.put(static_cast<int>(o.variant));
  w.put(static_cast<int>(o.contact_z));
  w.put(o.z_fixed);
  w.put(static_cast<int>(o.size_mapping));
  w.put(static_cast<int>(o.tangential_law));
  w.put(o.contact_eta);
  w.put_string(o.table_path);
  w.put(p.temperature.start_K);
  for (const auto& s : p.temperature.segments) {
    w.put(static_cast<int>(s.kind));
    w.put(s.rate_K_s);
    w.put(s.target_K);
    w.put(s.duration_s);
  }
  w.put_string(p.scheme);
  const QuasiStaticOptions& q = p.quasi_static;
  for (double v : {q.max_step_strain, q.max_dT_per_step_K, q.cg_tolerance, q.background_drag, q.max_dt_s,
                   q.error_tolerance})
    w.put(v);
  w.put(q.cg_max_iterations);
  w.put(static_cast<int>(q.integrator));
  w.put(static_cast<int>(q.step_control));
  w.put(static_cast<int>(q.preconditioner));
  const ExplicitOptions& e = p.explicit_scheme;
  w.put(static_cast<int>(e.mass_scaling));
  for (double v : {e.mass_scale, e.max_step_strain, e.fixed_dt_s, e.max_dT_per_step_K, e.max_dt_s,
                   e.background_drag, e.inertia_ratio_limit})
    w.put(v);
  w.put(p.applied_pressure_Pa);
  w.put(p.neighbor_skin_fraction);
  w.put(p.sort_every_rebuilds);
  if (p.output.early_every_density > 0) {  // caps the steps; hashed only when on (older hashes stay valid)
    w.put(p.output.early_every_density);
    w.put(p.output.early_window_density);
  }
  return sha256_bytes(w.bytes());
}

const EquilibriumSurfaces& tables_for(const SimulationParams& p) {
  if (p.model.table_path.empty()) return shipped_equilibrium_surfaces(p.material.dihedral_psi_deg);
  static std::map<std::string, std::unique_ptr<EquilibriumSurfaces>> cache;
  static std::mutex m;
  std::lock_guard<std::mutex> lock(m);
  auto& slot = cache[p.model.table_path];
  if (!slot) slot = std::make_unique<EquilibriumSurfaces>(load_equilibrium_surfaces(p.model.table_path));
  return *slot;
}

void validate_params(const SimulationParams& p) {
  auto positive = [](double v, const char* what) {
    if (!(v > 0) || !std::isfinite(v)) throw InputError(std::string("parameters: ") + what + " must be positive and finite");
  };
  positive(p.material.surface_energy_J_m2, "material.surface_energy_J_m2");
  positive(p.material.atomic_volume_m3, "material.atomic_volume_m3");
  positive(p.material.dDb0_m3_s, "material.dDb0_m3_s");
  positive(p.quasi_static.max_step_strain, "quasi_static.max_step_strain");
  positive(p.quasi_static.cg_tolerance, "quasi_static.cg_tolerance");
  positive(p.quasi_static.error_tolerance, "quasi_static.error_tolerance");
  if (!(p.quasi_static.max_dT_per_step_K >= 0))
    throw InputError("parameters: quasi_static.max_dT_per_step_K must be >= 0 (0: no cap)");
  if (p.quasi_static.step_control == StepControl::error && p.quasi_static.integrator != Integrator::heun)
    throw InputError("parameters: quasi_static.step_control 'error' needs integrator 'heun' (its embedded "
                     "Euler step is the error estimate); use step_control 'strain' with 'euler'");
  positive(p.quasi_static.max_dt_s, "quasi_static.max_dt_s");
  positive(p.model.contact_eta, "model.contact_eta");
  positive(p.neighbor_skin_fraction, "neighbor_skin_fraction");
  if (p.material.Qb_J_mol < 0) throw InputError("parameters: material.Qb_J_mol must be >= 0");
  if (p.material.tangential_viscosity_mu < 0) throw InputError("parameters: material.tangential_viscosity_mu must be >= 0");
  if (p.quasi_static.background_drag < 0) throw InputError("parameters: quasi_static.background_drag must be >= 0");
  if (p.quasi_static.cg_max_iterations < 1) throw InputError("parameters: quasi_static.cg_max_iterations must be >= 1");
  if (p.threads < 1) throw InputError("parameters: threads must be >= 1");
  if (p.scheme != "quasi_static" && p.scheme != "explicit")
    throw InputError("parameters: scheme '" + p.scheme + "' is unknown (quasi_static or explicit)");
  const ExplicitOptions& e = p.explicit_scheme;
  positive(e.mass_scale, "explicit.mass_scale");
  positive(e.max_step_strain, "explicit.max_step_strain");
  positive(e.max_dT_per_step_K, "explicit.max_dT_per_step_K");
  positive(e.max_dt_s, "explicit.max_dt_s");
  positive(e.inertia_ratio_limit, "explicit.inertia_ratio_limit");
  if (e.fixed_dt_s < 0) throw InputError("parameters: explicit.fixed_dt_s must be >= 0");
  if (e.background_drag < 0) throw InputError("parameters: explicit.background_drag must be >= 0");
  if (p.stop.density <= 0 && p.stop.time_s <= 0 && p.stop.steps <= 0)
    throw InputError("parameters: no stop criterion (stop.density, stop.time_s or stop.steps)");
}

}  // namespace

struct Simulation::Impl {
  SimulationParams params;
  const EquilibriumSurfaces* tables = nullptr;
  TemperatureProgram program{TemperatureProgramSpec{}};
  int n = 0;
  int threads = 1;

  // State (particles in spatially sorted order; id maps to the input order).
  std::vector<Vec3> x;
  std::vector<double> r;
  std::vector<int> id;
  double box = 0, t = 0;
  long step_count = 0;
  Eigen::VectorXd q;  // last solution, warm start
  NeighborList list;
  long rebuilds_since_sort = 0;
  std::vector<std::uint64_t> prev_contact_keys;  // sorted (i * n + j) of the previous evaluation
  bool have_prev_contacts = false;

  double dt_next = 0;  // error control's next trial step (0: none yet)

  // Cholesky preconditioner: the factor, the state it was made at (to make it again, bitwise,
  // after a restore: contact pairs, positions, box, time) and the cost of the CG iterations it
  // has let through since, beyond what a fresh factor needs.
  CholeskyPreconditioner chol;
  std::vector<std::pair<int, int>> chol_pairs;
  std::vector<Vec3> chol_x;
  double chol_box = 0, chol_t = 0, chol_excess_s = 0;
  long factorizations = 0;
  bool factor_saved() const { return !chol_x.empty(); }  // a factor was made and not dropped
  long solves = 0, rejected_steps = 0;

  // Counters and outputs.
  long formed_since_sample = 0, lost_since_sample = 0;
  long law_evaluations = 0, out_of_range_evaluations = 0, cg_iterations_total = 0;
  std::vector<Sample> samples;
  std::array<double, 4> t_cross{kNaN, kNaN, kNaN, kNaN};
  double wall_before = 0;  // wall time of earlier (restored) segments
  bool stopped = false;
  Failure failure = Failure::none;
  std::string failure_message, stop_reason;
  double volume_solid = 0;

  // Scratch of the current evaluation.
  std::vector<ContactGeometry> contacts;
  std::vector<int> z;
  QuasiStaticSystem sys;
  SolveReport last_solve;
  std::chrono::steady_clock::time_point wall_start = std::chrono::steady_clock::now();

  double density() const { return density_in_box(box); }
  double density_in_box(double L) const { return volume_solid / (L * L * L); }
  double wall_now() const {
    return wall_before + std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  }

  void init(const Configuration& c, const SimulationParams& p) {
    c.validate("packing");
    validate_params(p);
    params = p;
    threads = p.threads;
    tables = &tables_for(p);
    program = TemperatureProgram(p.temperature);
    n = static_cast<int>(c.size());
    box = c.box_m;
    x = c.position_m;
    r = c.radius_m;
    id.resize(n);
    for (int i = 0; i < n; ++i) {
      id[i] = i;
      for (int k = 0; k < 3; ++k) x[i][k] -= box * std::floor(x[i][k] / box);
    }
    for (double ri : r) volume_solid += 4.0 / 3.0 * kPi * ri * ri * ri;
    q.setZero(6 * static_cast<Eigen::Index>(n) + 1);
  }

  double skin() const { return params.neighbor_skin_fraction * *std::max_element(r.begin(), r.end()); }

  // Reorders particles by cell (spatial locality for the contact and gather loops).
  void spatial_sort() {
    CellList cl;
    const double rmax = *std::max_element(r.begin(), r.end());
    cl.build(x, box, std::min(0.5 * box, params.model.contact_eta * 2 * rmax + skin()));
    const std::vector<int>& order = cl.cell_particles();
    std::vector<int> new_index(n);
    for (int k = 0; k < n; ++k) new_index[order[k]] = k;
    auto permute = [&](auto& v) {
      auto old = v;
      for (int k = 0; k < n; ++k) v[k] = old[order[k]];
    };
    permute(x);
    permute(r);
    permute(id);
    Eigen::VectorXd q_old = q;
    for (int k = 0; k < n; ++k) q.segment<6>(6 * k) = q_old.segment<6>(6 * order[k]);
    for (auto& key : prev_contact_keys) {
      const int i = new_index[key / n], j = new_index[key % n];
      key = static_cast<std::uint64_t>(std::min(i, j)) * n + std::max(i, j);
    }
    std::sort(prev_contact_keys.begin(), prev_contact_keys.end());
    drop_factor();  // its unknowns were in the old order
  }

  void ensure_list() {
    if (!list.needs_rebuild(x, box)) return;
    if (list.builds() == 0 || ++rebuilds_since_sort >= params.sort_every_rebuilds) {
      spatial_sort();
      rebuilds_since_sort = 0;
    }
    list.build(x, r, box, params.model.contact_eta, skin(), threads);
  }

  // Contacts, coordination, law and solve at positions xs, box L, time ts. Returns false on failure.
  // Contacts, coordination and the assembled system (law, rows, rhs) at positions xs, box L, time ts.
  // Coordination of the contacts cs and the system of the law at time ts on them, into zs and s
  // (shared by the step's evaluation and the remaking of a saved factor: the same arithmetic).
  void assemble_system(const std::vector<ContactGeometry>& cs, double L, double ts, double drag_rel,
                       std::vector<int>& zs, QuasiStaticSystem& s) const {
    zs.assign(n, 0);
    for (const auto& c : cs) ++zs[c.i], ++zs[c.j];
    const double mean_z = n ? 2.0 * cs.size() / n : 0;
    const ContactLaw law = ContactLaw::at(params.material, params.model, *tables, program.at(ts), mean_z);
    const Preconditioner own = params.quasi_static.preconditioner == Preconditioner::incomplete_cholesky
                                   ? Preconditioner::incomplete_cholesky
                                   : Preconditioner::block_jacobi;  // cholesky: the fallback's
    s.assemble(cs, r, zs, law, L * L * L, params.applied_pressure_Pa, drag_rel, own, threads);
  }

  bool assemble_at(const std::vector<Vec3>& xs, double L, double ts, double drag_rel) {
    list.find_contacts(xs, r, L, contacts, threads);
    assemble_system(contacts, L, ts, drag_rel, z, sys);
    const double mean_z = n ? 2.0 * contacts.size() / n : 0;
    law_evaluations += static_cast<long>(contacts.size());
    out_of_range_evaluations += sys.out_of_range;
    if (contacts.empty()) return fail(Failure::singular, "no contacts in the packing: nothing can sinter");
    // Without tangential viscosity (eta_t = mu x ... for both tangential laws) the contacts are
    // central dashpots: Z N / 2 constraints on 3 N translations leave a mechanism below Z = 6,
    // resisted by the background drag alone (the run would crawl in ever shorter steps).
    if (params.material.tangential_viscosity_mu == 0 && mean_z < 6)
      return fail(Failure::singular, "tangential_viscosity_mu = 0 at mean Z = " + std::to_string(mean_z) +
                                         " < 6: central contacts alone leave the network a mechanism");
    return true;
  }

  // ---- Cholesky preconditioner: when to factorise ----
  // A fresh factor solves in ~3 iterations (box coupling); iterations beyond that are what an
  // aged factor costs. Refactorise once their cost since the last factorisation exceeds that of
  // one factorisation (rent-or-buy: at most twice the best policy in hindsight). Costs are
  // modelled, not timed, so that the policy (and the run) is deterministic: factorisation at
  // kFactorFlops flop/s (BLAS-3), a CG iteration at kSolveFlops flop/s on the factor's two
  // triangular solves plus the matrix-free product.
  static constexpr int kFreshFactorIterations = 4;
  static constexpr double kFactorFlops = 5e9, kSolveFlops = 0.7e9, kApplyPerContact_s = 3e-8;
  double factor_cost_s() const { return chol.stats().factor_flops / kFactorFlops; }
  double factor_iteration_s() const {
    return 4 * chol.stats().factor_nnz / kSolveFlops + kApplyPerContact_s * double(sys.rows().size());
  }
  void drop_factor() {
    chol.reset();
    chol_pairs.clear();
    chol_x.clear();
    chol_excess_s = 0;
  }

  // The factor for the system just assembled at (xs, L, ts): the kept one unless it is due for
  // renewal (or was lost in a restore: then it is made again from its own state). Null when the
  // factorisation fails (CG falls back to block-Jacobi for this solve).
  const CholeskyPreconditioner* factor_for(const std::vector<Vec3>& xs, double L, double ts) {
    if (factor_saved() && !chol.ready()) remake_factor();
    if (!chol.ready() || chol_excess_s > factor_cost_s()) {
      chol_pairs.resize(contacts.size());
      for (std::size_t c = 0; c < contacts.size(); ++c) chol_pairs[c] = {contacts[c].i, contacts[c].j};
      chol_x = xs;
      chol_box = L;
      chol_t = ts;
      chol_excess_s = 0;
      ++factorizations;
      if (!chol.factorize(sys)) drop_factor();  // not positive definite to CHOLMOD: block-Jacobi
    }
    return chol.ready() ? &chol : nullptr;
  }

  // The system of the factor's saved state assembled again (same contacts, law and arithmetic).
  void remake_factor() {
    std::vector<ContactGeometry> cs(chol_pairs.size());
    for (std::size_t c = 0; c < chol_pairs.size(); ++c) {
      const auto [i, j] = chol_pairs[c];
      cs[c] = pair_geometry(i, j, minimum_image(chol_x[j] - chol_x[i], chol_box));
    }
    std::vector<int> zc;
    QuasiStaticSystem s0;
    s0.law_kernel = sys.law_kernel;
    assemble_system(cs, chol_box, chol_t, params.quasi_static.background_drag, zc, s0);
    chol.factorize(s0);
  }

  // Quasi-static: assemble and solve K q = b at (xs, L, ts).
  bool evaluate(const std::vector<Vec3>& xs, double L, double ts, Eigen::VectorXd& qs) {
    if (!assemble_at(xs, L, ts, params.quasi_static.background_drag)) return false;
    if (sys.singular_particle >= 0)
      return fail(Failure::singular,
                  "particle " + std::to_string(id[sys.singular_particle]) + " (Z = " +
                      std::to_string(z[sys.singular_particle]) +
                      ") has a motion without resistance (no contact, or with Z <= 2 the rotation about "
                      "the line through its contact points) " +
                      (params.quasi_static.background_drag > 0
                           ? "that background_drag = " + std::to_string(params.quasi_static.background_drag) +
                                 " resists too weakly (a block pivot below half of what the drag guarantees, or below 1e-15)"
                           : std::string("and background_drag = 0")));
    const CholeskyPreconditioner* direct = nullptr;
    if (params.quasi_static.preconditioner == Preconditioner::cholesky) direct = factor_for(xs, L, ts);
    last_solve = solve(sys, qs, params.quasi_static.cg_tolerance, params.quasi_static.cg_max_iterations, direct);
    cg_iterations_total += last_solve.iterations;
    ++solves;
    if (direct) chol_excess_s += std::max(0, last_solve.iterations - kFreshFactorIterations) * factor_iteration_s();
    if (!last_solve.finite) return fail(Failure::non_finite, "the velocity solve produced non-finite values");
    if (!last_solve.converged && last_solve.residual > 100 * params.quasi_static.cg_tolerance)
      return fail(Failure::solver_stalled, "CG did not converge: relative residual " +
                                               std::to_string(last_solve.residual) + " after " +
                                               std::to_string(last_solve.iterations) + " iterations");
    return true;
  }

  bool fail(Failure f, std::string msg) {
    failure = f;
    failure_message = std::move(msg);
    stop_reason = "failure";
    stopped = true;
    return false;
  }

  void count_contact_changes() {
    std::vector<std::uint64_t> keys(contacts.size());
    for (std::size_t c = 0; c < contacts.size(); ++c)
      keys[c] = static_cast<std::uint64_t>(contacts[c].i) * n + contacts[c].j;
    // Already ascending: the neighbour list is sorted by (i, j) and contacts keep its order.
    if (have_prev_contacts) {
      std::size_t a = 0, b = 0;
      long common = 0;
      while (a < prev_contact_keys.size() && b < keys.size()) {
        if (prev_contact_keys[a] == keys[b]) ++common, ++a, ++b;
        else if (prev_contact_keys[a] < keys[b]) ++a;
        else ++b;
      }
      lost_since_sample += static_cast<long>(prev_contact_keys.size()) - common;
      formed_since_sample += static_cast<long>(keys.size()) - common;
    }
    prev_contact_keys = std::move(keys);
    have_prev_contacts = true;
  }

  Sample make_sample() const {
    Sample s;
    s.step = step_count;
    s.t_s = t;
    s.temperature_K = program.at(t);
    s.density = density();
    s.mean_z = n ? 2.0 * contacts.size() / n : 0;
    s.box_m = box;
    s.strain_rate_1_s = q.size() ? q[q.size() - 1] : 0;
    double sum = 0, sq = 0;
    for (double v : sys.neck_ratio()) sum += v, sq += v * v;
    const double nc = static_cast<double>(sys.neck_ratio().size());
    if (nc > 0) {
      s.neck_ratio_mean = sum / nc;
      s.neck_ratio_sd = std::sqrt(std::max(0.0, sq / nc - s.neck_ratio_mean * s.neck_ratio_mean));
    }
    s.contacts = static_cast<long>(contacts.size());
    s.contacts_formed = formed_since_sample;
    s.contacts_lost = lost_since_sample;
    s.solver_iterations = last_solve.iterations;
    s.solver_residual = last_solve.residual;
    s.inertia_ratio = inertia_ratio;
    s.background_drag_N_s_m = sys.drag;
    s.out_of_range_fraction = law_evaluations ? double(out_of_range_evaluations) / law_evaluations : 0;
    s.wall_s = wall_now();
    for (int zi : z) ++s.z_histogram[std::min(zi, kZHistogramBins - 1)];
    return s;
  }

  bool stop_criterion_met() {
    const StopCriteria& sc = params.stop;
    if (sc.density > 0 && density() >= sc.density) return stop_reason = "density", true;
    if (sc.time_s > 0 && t >= sc.time_s * (1 - 1e-12)) return stop_reason = "time", true;
    if (sc.steps > 0 && step_count >= sc.steps) return stop_reason = "steps", true;
    return false;
  }

  bool sample_due() const {
    if (samples.empty()) return true;
    const Sample& last = samples.back();
    return density() - last.density >= params.output.every_density ||
           t - last.t_s >= params.output.every_time_s ||
           (early_sampling() && density() - last.density >= params.output.early_every_density);
  }

  // Inside the early-sampling window (OutputOptions::early_every_density).
  bool early_sampling() const {
    const OutputOptions& o = params.output;
    return o.early_every_density > 0 && !samples.empty() && density() < samples.front().density + o.early_window_density;
  }

  // Time step from velocities qs (and, if given, a second velocity field qs2: the smaller step
  // of the two, in one pass over the contacts): the largest contact displacement <=
  // max_step_strain R*, the temperature change <= max_dT, dt <= max_dt, and no step across a
  // temperature breakpoint or the stop time.
  double choose_dt(const Eigen::VectorXd& qs, double max_step_strain, double max_dT, double max_dt,
                   const Eigen::VectorXd* qs2 = nullptr) const {
    double vmax_over_r = 0;
    for (std::size_t c = 0; c < sys.rows().size(); ++c) {
      const ContactRow& row = sys.rows()[c];
      double v = sys.relative_velocity(c, qs.data()).norm();
      if (qs2) v = std::max(v, sys.relative_velocity(c, qs2->data()).norm());
      vmax_over_r = std::max(vmax_over_r, v / ContactLaw::effective_radius(r[row.i], r[row.j]));
    }
    double dt = max_dt;
    if (vmax_over_r > 0) dt = std::min(dt, max_step_strain / vmax_over_r);
    return cap_dt(dt, max_dT);
  }

  bool dt_ok(double dt) {
    if (dt > 1e-30 * std::max(1.0, t) && std::isfinite(dt)) return true;
    return fail(Failure::step_underflow, "time step underflow (dt = " + std::to_string(dt) + " s)");
  }

  double cap_dt(double dt, double max_dT) const {
    const double rate = std::abs(program.rate_at(t));
    if (rate > 0 && max_dT > 0) dt = std::min(dt, max_dT / rate);
    // Early sampling: a step raises the density by about -3 rho edot dt (edot: the box rate of
    // the current velocities); keep that within one sample interval.
    if (early_sampling() && q.size() > 0 && q[q.size() - 1] < 0)
      dt = std::min(dt, params.output.early_every_density / (-3 * density() * q[q.size() - 1]));
    const double tb = program.next_breakpoint(t);
    if (tb - t > 0 && tb - t < dt) dt = tb - t;
    if (params.stop.time_s > 0 && params.stop.time_s - t > 0) dt = std::min(dt, params.stop.time_s - t);
    return dt;
  }

  // Positions after moving with solution qs for dt (affine part as an exact box scaling).
  void advance(const std::vector<Vec3>& x0, double L0, const Eigen::VectorXd& qs, double dt,
               std::vector<Vec3>& x1, double& L1) const {
    const double scale = std::exp(qs[qs.size() - 1] * dt);
    L1 = L0 * scale;
    x1.resize(n);
    for (int i = 0; i < n; ++i) {
      Vec3 p = x0[i] * scale + qs.segment<3>(6 * i) * dt;
      for (int k = 0; k < 3; ++k) p[k] -= L1 * std::floor(p[k] / L1);
      x1[i] = p;
    }
  }

  void record_crossings(double t0, double rho0, double t1, double rho1) {
    for (int k = 0; k < 4; ++k) {
      const double level = kSummaryDensities[k];
      if (std::isnan(t_cross[k]) && rho0 < level && rho1 >= level)
        t_cross[k] = t0 + (t1 - t0) * (level - rho0) / (rho1 - rho0);
    }
  }

  // After the evaluation at the start of a step (shared by both schemes): contact changes, the
  // sample when due, and the stop test. Returns false when the run has stopped.
  bool observe_and_continue() {
    count_contact_changes();
    const bool done = stop_criterion_met();
    if (sample_due() || done) {
      samples.push_back(make_sample());
      formed_since_sample = lost_since_sample = 0;
    }
    if (done) stopped = true;
    return !done;
  }

  void commit_step(std::vector<Vec3> x1, double L1, double dt) {
    const double rho0 = density(), t0 = t;
    x = std::move(x1);
    box = L1;
    t += dt;
    ++step_count;
    record_crossings(t0, rho0, t, density());
  }

  bool step() {
    if (stopped) return false;
    if (params.scheme == "explicit") return explicit_step();
    ensure_list();
    if (!evaluate(x, box, t, q)) return false;
    if (!observe_and_continue()) return false;
    const QuasiStaticOptions& o = params.quasi_static;
    if (o.step_control == StepControl::error) return error_controlled_step();
    const double dt = choose_dt(q, o.max_step_strain, o.max_dT_per_step_K, o.max_dt_s);
    if (!dt_ok(dt)) return false;
    std::vector<Vec3> x1;
    double L1 = 0;
    advance(x, box, q, dt, x1, L1);
    if (params.quasi_static.integrator == Integrator::heun) {
      // Predictor-corrector: velocity at the predicted state, then the mean of both.
      Eigen::VectorXd q2 = q;
      if (!evaluate_predicted(x1, L1, t + dt, q2)) return false;
      const Eigen::VectorXd qm = 0.5 * (q + q2);
      advance(x, box, qm, dt, x1, L1);
      q = q2;
    }
    commit_step(std::move(x1), L1, dt);
    return true;
  }

  bool evaluate_predicted(const std::vector<Vec3>& x1, double L1, double t1, Eigen::VectorXd& q1) {
    if (list.needs_rebuild(x1, L1)) list.build(x1, r, L1, params.model.contact_eta, skin(), threads);
    return evaluate(x1, L1, t1, q1);
  }

  // The local error of a Heun step, its Heun-minus-Euler difference, measured where the law
  // sees it: the change dt/2 |v_n2 - v_n1| of each contact's centre distance over its R* (on the
  // contacts of the predicted state, whose system is the last assembled), as an RMS over
  // contacts (the mean square keeps one fast small contact from setting everyone's step), or
  // the box strain dt/2 |edot2 - edot1| doubled (a contact distance is ~2 R*; the density's
  // error), whichever is larger. Motions along the network's near-mechanisms, which the CG
  // leaves least converged, change no contact distance and do not count.
  double local_error(const Eigen::VectorXd& q1, const Eigen::VectorXd& q2, double dt) const {
    const auto& rows = sys.rows();
    double sum = 0;
    Eigen::VectorXd dq = q2 - q1;
    for (std::size_t c = 0; c < rows.size(); ++c) {
      const ContactRow& row = rows[c];
      const Vec3 n(row.nx, row.ny, row.nz);
      const double dvn = sys.relative_velocity(c, dq.data()).dot(n);
      const double rs = ContactLaw::effective_radius(r[row.i], r[row.j]);
      sum += dvn * dvn / (rs * rs);
    }
    const double box_error = 2 * std::abs(dq[dq.size() - 1]);
    return 0.5 * dt * std::max(std::sqrt(sum / std::max<std::size_t>(1, rows.size())), box_error);
  }

  // Heun with its embedded Euler estimate (q at x is the start velocity). A step whose error
  // exceeds the tolerance is redone with a smaller dt. A contact born or lost inside a step is
  // seen by the predictor's evaluation (its contact set is that of the predicted positions): its
  // jump in the velocities enters the estimate, and a step that crosses many such events at
  // once is shrunk like any other step with a large error.
  bool error_controlled_step() {
    const QuasiStaticOptions& o = params.quasi_static;
    constexpr double kSafety = 0.9, kShrinkMin = 0.2, kGrowMax = 5;
    constexpr int kMaxRejections = 60;
    constexpr double kEarlyOvershoot = 1.5;
    // First step: the displacement estimate at the strain default; later: the controller's.
    double dt = dt_next > 0 ? dt_next : choose_dt(q, QuasiStaticOptions{}.max_step_strain, 0, o.max_dt_s);
    bool rejected = false;
    for (int attempt = 0;; ++attempt) {
      dt = cap_dt(std::min(dt, o.max_dt_s), o.max_dT_per_step_K);
      if (!dt_ok(dt)) return false;
      std::vector<Vec3> x1;
      double L1 = 0;
      advance(x, box, q, dt, x1, L1);
      Eigen::VectorXd q2 = q;
      if (!evaluate_predicted(x1, L1, t + dt, q2)) return false;
      const double ratio = local_error(q, q2, dt) / o.error_tolerance;
      const double factor = ratio > 0 ? kSafety / std::sqrt(ratio) : kGrowMax;
      if (ratio <= 1) {
        advance(x, box, 0.5 * (q + q2), dt, x1, L1);
        // Early sampling: the cap in cap_dt is an estimate from the start velocities; a step
        // that still rose the density by more than 1.5 sample intervals is redone shorter.
        const double rise = density_in_box(L1) - density();
        if (early_sampling() && rise > kEarlyOvershoot * params.output.early_every_density &&
            attempt < kMaxRejections) {
          ++rejected_steps;
          dt *= params.output.early_every_density / rise;
          continue;
        }
        q = std::move(q2);
        dt_next = dt * std::clamp(factor, kShrinkMin, rejected ? 1.0 : kGrowMax);
        commit_step(std::move(x1), L1, dt);
        return true;
      }
      ++rejected_steps;
      rejected = true;
      if (attempt >= kMaxRejections)
        return fail(Failure::step_underflow, "error control rejected " + std::to_string(attempt + 1) +
                                                 " steps in a row (dt = " + std::to_string(dt) + " s)");
      dt *= std::max(kShrinkMin, factor);
    }
  }

  // ---- explicit scheme: velocity Verlet with scaled masses (MODEL.md section 7) ----
  Eigen::VectorXd inv_mass;        // per degree of freedom; 0 freezes a dof without resistance
  double inertia_ratio = 0;

  void compute_masses(double dt) {
    const ExplicitOptions& o = params.explicit_scheme;
    Eigen::VectorXd m(q.size());
    if (o.mass_scaling == MassScaling::density) {
      double msum = 0;
      for (int i = 0; i < n; ++i) {
        const double mi = o.mass_scale * params.material.solid_density_kg_m3 * 4.0 / 3.0 * kPi * r[i] * r[i] * r[i];
        m.segment<3>(6 * i).setConstant(mi);
        m.segment<3>(6 * i + 3).setConstant(0.4 * mi * r[i] * r[i]);
        msum += mi;
      }
      m[m.size() - 1] = msum * box * box / 4;  // affine mode: sum m |x - centre|^2, uniform cube
    } else {
      // Traces of the diagonal damping blocks bound their largest eigenvalues.
      std::vector<double> ta(n, 0), tc(n, 0);
      double kbox = 0;
      for (const ContactRow& row : sys.rows()) {
        const double tr = row.eta_n + 2 * row.eta_t;
        ta[row.i] += tr;
        ta[row.j] += tr;
        tc[row.i] += 2 * row.ai * row.ai * row.eta_t;
        tc[row.j] += 2 * row.aj * row.aj * row.eta_t;
        kbox += row.eta_n * row.len() * row.len();
      }
      for (int i = 0; i < n; ++i) {
        m.segment<3>(6 * i).setConstant(o.mass_scale * dt * (ta[i] + 3 * sys.drag));
        m.segment<3>(6 * i + 3).setConstant(o.mass_scale * dt * (tc[i] + 3 * sys.drag * r[i] * r[i]));
      }
      m[m.size() - 1] = o.mass_scale * dt * (kbox + sys.drag_box);
    }
    inv_mass.resize(m.size());
    for (Eigen::Index k = 0; k < m.size(); ++k) inv_mass[k] = m[k] > 0 ? 1 / m[k] : 0;
  }

  // f = b - K qs: the generalised force (minus the gradient of Phi) at velocities qs.
  Eigen::VectorXd generalised_force(const Eigen::VectorXd& qs) const {
    Eigen::VectorXd kq(qs.size());
    sys.apply(qs.data(), kq.data());
    return sys.rhs() - kq;
  }

  void remove_mean_translation(Eigen::VectorXd& qs) const {
    Vec3 mean = Vec3::Zero();
    for (int i = 0; i < n; ++i) mean += qs.segment<3>(6 * i);
    mean /= std::max(1, n);
    for (int i = 0; i < n; ++i) qs.segment<3>(6 * i) -= mean;
  }

  // One force evaluation per step (the usual DEM form of velocity Verlet with velocity-dependent
  // forces): q holds the latest (half-step) velocities, f = b(x_n) - K(x_n) q,
  //   q <- q + dt M^-1 f,   x <- x + dt q.
  // For a damping mode lambda of M^-1 K the amplification is 1 - dt lambda: stable for
  // dt < 2 / lambda_max (MODEL.md section 7).
  bool explicit_step() {
    const ExplicitOptions& o = params.explicit_scheme;
    ensure_list();
    if (!assemble_at(x, box, t, o.background_drag)) return false;
    if (!observe_and_continue()) return false;
    // Step: fixed, or from the larger of the current velocities and the single-particle relaxed
    // estimate P^-1 b (the velocities start at rest).
    double dt = 0;
    Eigen::VectorXd est(q.size());  // also the kinetic-energy scale of the blow-up test
    sys.precondition(sys.rhs().data(), est.data());
    if (o.fixed_dt_s > 0) {
      dt = cap_dt(o.fixed_dt_s, o.max_dT_per_step_K);
    } else {
      dt = choose_dt(q, o.max_step_strain, o.max_dT_per_step_K, o.max_dt_s, &est);
    }
    if (!dt_ok(dt)) return false;
    compute_masses(dt);
    Eigen::VectorXd q1 = q + dt * inv_mass.cwiseProduct(generalised_force(q));
    remove_mean_translation(q1);
    if (!q1.allFinite())
      return fail(Failure::non_finite, "explicit step produced non-finite velocities (dt = " + std::to_string(dt) + " s)");
    // Inertia ratio: |M dq/dt| over |b| on all degrees of freedom, torques scaled by 1/r_i and the
    // box row by 1/L so that every entry is a force.
    double inertial = 0, applied = 0;
    for (Eigen::Index d = 0; d < q1.size(); ++d) {
      const bool box_dof = d == q1.size() - 1;
      const double scale = box_dof ? 1 / box : (d % 6 < 3 ? 1.0 : 1 / r[d / 6]);
      const double m = inv_mass[d] > 0 ? 1 / inv_mass[d] : 0;
      inertial += std::pow(scale * m * (q1[d] - q[d]) / dt, 2);
      applied += std::pow(scale * sys.rhs()[d], 2);
    }
    inertia_ratio = applied > 0 ? std::sqrt(inertial / applied) : 0;
    // Growing kinetic energy: far above that of the single-particle relaxed velocities P^-1 b,
    // which bounds it within a stable transient.
    double ke = 0, ke_ref = 0;
    for (Eigen::Index d = 0; d < q1.size(); ++d)
      if (inv_mass[d] > 0) ke += 0.5 * q1[d] * q1[d] / inv_mass[d], ke_ref += 0.5 * est[d] * est[d] / inv_mass[d];
    if (ke > 1e4 * ke_ref && ke_ref > 0)
      return fail(Failure::diverged, "explicit scheme unstable: kinetic energy " + std::to_string(ke / ke_ref) +
                                         " times that of the relaxed velocities (dt = " + std::to_string(dt) + " s)");
    if (inertia_ratio > o.inertia_ratio_limit)
      return fail(Failure::diverged, "explicit scheme unstable: inertia ratio " + std::to_string(inertia_ratio) +
                                         " exceeds " + std::to_string(o.inertia_ratio_limit) + " (dt = " +
                                         std::to_string(dt) + " s)");
    std::vector<Vec3> x1;
    double L1 = 0;
    advance(x, box, q1, dt, x1, L1);
    q = std::move(q1);
    commit_step(std::move(x1), L1, dt);
    return true;
  }

  // ---- checkpoint ----
  std::string serialize() const {
    ByteWriter w;
    w.put(kCheckpointMagic);
    w.put(kCheckpointVersion);
    w.put_string(params_fingerprint(params));
    w.put(n);
    w.put_vector(x);
    w.put_vector(r);
    w.put_vector(id);
    w.put(box);
    w.put(t);
    w.put(step_count);
    w.put_vector(std::vector<double>(q.data(), q.data() + q.size()));
    const NeighborList::Saved s = list.save();
    w.put_vector(s.pairs);
    w.put_vector(s.x_ref);
    w.put(s.box_ref);
    w.put(s.eta);
    w.put(s.skin);
    w.put(s.rc_max);
    w.put(s.builds);
    w.put(rebuilds_since_sort);
    w.put_vector(prev_contact_keys);
    w.put(have_prev_contacts);
    w.put(formed_since_sample);
    w.put(lost_since_sample);
    w.put(law_evaluations);
    w.put(out_of_range_evaluations);
    w.put(cg_iterations_total);
    w.put_vector(samples);
    w.put(t_cross);
    w.put(wall_now());
    w.put(stopped);
    w.put(static_cast<int>(failure));
    w.put_string(failure_message);
    w.put_string(stop_reason);
    w.put(volume_solid);
    w.put(inertia_ratio);
    w.put(dt_next);
    w.put(solves);
    w.put(rejected_steps);
    w.put_vector(chol_pairs);
    w.put_vector(chol_x);
    w.put(chol_box);
    w.put(chol_t);
    w.put(chol_excess_s);
    w.put(factorizations);
    return w.finish_with_checksum();
  }

  void deserialize(const std::string& path, const SimulationParams& p) {
    ByteReader rd(read_file_bytes(path), path);
    if (rd.get<std::uint64_t>() != kCheckpointMagic) throw InputError(path + ": not a sinter checkpoint");
    const auto version = rd.get<std::uint32_t>();
    if (version != kCheckpointVersion)
      throw InputError(path + ": checkpoint version " + std::to_string(version) + ", this build reads " +
                       std::to_string(kCheckpointVersion));
    if (rd.get_string() != params_fingerprint(p))
      throw InputError(path + ": checkpoint was written with different parameters");
    validate_params(p);
    params = p;
    threads = p.threads;
    tables = &tables_for(p);
    program = TemperatureProgram(p.temperature);
    n = rd.get<int>();
    x = rd.get_vector<Vec3>();
    r = rd.get_vector<double>();
    id = rd.get_vector<int>();
    box = rd.get<double>();
    t = rd.get<double>();
    step_count = rd.get<long>();
    const auto qv = rd.get_vector<double>();
    q = Eigen::Map<const Eigen::VectorXd>(qv.data(), static_cast<Eigen::Index>(qv.size()));
    NeighborList::Saved s;
    s.pairs = rd.get_vector<std::pair<int, int>>();
    s.x_ref = rd.get_vector<Vec3>();
    s.box_ref = rd.get<double>();
    s.eta = rd.get<double>();
    s.skin = rd.get<double>();
    s.rc_max = rd.get<double>();
    s.builds = rd.get<long>();
    list.restore(std::move(s));
    rebuilds_since_sort = rd.get<long>();
    prev_contact_keys = rd.get_vector<std::uint64_t>();
    have_prev_contacts = rd.get<bool>();
    formed_since_sample = rd.get<long>();
    lost_since_sample = rd.get<long>();
    law_evaluations = rd.get<long>();
    out_of_range_evaluations = rd.get<long>();
    cg_iterations_total = rd.get<long>();
    samples = rd.get_vector<Sample>();
    t_cross = rd.get<std::array<double, 4>>();
    wall_before = rd.get<double>();
    stopped = rd.get<bool>();
    failure = static_cast<Failure>(rd.get<int>());
    failure_message = rd.get_string();
    stop_reason = rd.get_string();
    volume_solid = rd.get<double>();
    inertia_ratio = rd.get<double>();
    dt_next = rd.get<double>();
    solves = rd.get<long>();
    rejected_steps = rd.get<long>();
    chol_pairs = rd.get_vector<std::pair<int, int>>();
    chol_x = rd.get_vector<Vec3>();
    chol_box = rd.get<double>();
    chol_t = rd.get<double>();
    chol_excess_s = rd.get<double>();
    factorizations = rd.get<long>();
    if (factor_saved() && (chol_x.size() != std::size_t(n) ||
                      std::any_of(chol_pairs.begin(), chol_pairs.end(), [&](const auto& p) {
                        return p.first < 0 || p.second < 0 || p.first >= n || p.second >= n;
                      })))
      throw InputError(path + ": inconsistent checkpoint contents (preconditioner state)");
    if (!rd.at_end() || n < 0 || x.size() != std::size_t(n) || r.size() != std::size_t(n) ||
        id.size() != std::size_t(n) || q.size() != 6 * n + 1)
      throw InputError(path + ": inconsistent checkpoint contents");
    wall_start = std::chrono::steady_clock::now();
  }
};

Simulation::Simulation(const Configuration& packing, const SimulationParams& params)
    : impl_(std::make_unique<Impl>()) {
  impl_->init(packing, params);
}
Simulation::Simulation(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Simulation::~Simulation() = default;
Simulation::Simulation(Simulation&&) noexcept = default;
Simulation& Simulation::operator=(Simulation&&) noexcept = default;

Simulation Simulation::restore(const std::string& path, const SimulationParams& params) {
  auto impl = std::make_unique<Impl>();
  impl->deserialize(path, params);
  return Simulation(std::move(impl));
}

void Simulation::save_checkpoint(const std::string& path) const {
  write_file_atomic(path, impl_->serialize());
}

bool Simulation::step() { return impl_->step(); }
bool Simulation::stopped() const { return impl_->stopped; }

void Simulation::run(const std::function<void(const Sample&)>& on_sample,
                     const std::function<bool()>& should_pause) {
  std::size_t reported = impl_->samples.size();
  while (!impl_->stopped) {
    if (should_pause && should_pause()) return;
    impl_->step();
    for (; reported < impl_->samples.size(); ++reported)
      if (on_sample) on_sample(impl_->samples[reported]);
  }
}

Sample Simulation::current_sample() const { return impl_->make_sample(); }
const std::vector<Sample>& Simulation::samples() const { return impl_->samples; }

Summary Simulation::summary() const {
  const Impl& m = *impl_;
  Summary s;
  s.time_to_density_s = m.t_cross;
  s.final_density = m.density();
  s.final_mean_z = m.samples.empty() ? 0 : m.samples.back().mean_z;
  s.final_time_s = m.t;
  s.steps = m.step_count;
  s.failure = m.failure;
  s.failure_message = m.failure_message;
  s.stop_reason = m.stop_reason;
  s.law_evaluations = m.law_evaluations;
  s.out_of_range_fraction = m.law_evaluations ? double(m.out_of_range_evaluations) / m.law_evaluations : 0;
  s.cg_iterations_total = m.cg_iterations_total;
  s.neighbor_rebuilds = m.list.builds();
  s.solves = m.solves;
  s.rejected_steps = m.rejected_steps;
  s.factorizations = m.factorizations;
  return s;
}

Configuration Simulation::configuration() const {
  const Impl& m = *impl_;
  Configuration c;
  c.box_m = m.box;
  c.position_m.resize(m.n);
  c.radius_m.resize(m.n);
  for (int k = 0; k < m.n; ++k) {
    c.position_m[m.id[k]] = m.x[k];
    c.radius_m[m.id[k]] = m.r[k];
  }
  return c;
}

const SimulationParams& Simulation::params() const { return impl_->params; }
const QuasiStaticSystem& Simulation::last_system() const { return impl_->sys; }
const Eigen::VectorXd& Simulation::last_solution() const { return impl_->q; }
long Simulation::neighbor_rebuilds() const { return impl_->list.builds(); }

}  // namespace sinter
