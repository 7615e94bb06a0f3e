// `sinter law`: the contact law as the solver evaluates it (shipped tables + Z blending), for
// equal spheres, as CSV: what Figure 2 of the paper plots, and a check of the tables by eye.
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "sinter/campaign/study.hpp"
#include "sinter/contact_law.hpp"
#include "sinter/types.hpp"

namespace sinter::app {

namespace {
struct LawOptions {
  std::vector<double> z{4, 6, 8, 10};
  double s_min = 1.60, s_max = 2.06;
  int points = 231;
  double psi_deg = 60;
  std::string extrapolation = "linear";  // model.table_extrapolation, read by the params reader
  std::string branch_switch = "ramp";    // model.branch_switch
  std::string z_branch = "open_pores";   // model.z_extrapolation_branch
};

void run_law(const LawOptions& o) {
  if (!(o.s_min > 0 && o.s_max > o.s_min)) throw InputError("sinter law: need 0 < --s-min < --s-max");
  if (o.points < 2) throw InputError("sinter law: --points must be at least 2");
  for (double z : o.z)
    if (!(z >= 0 && z <= 20)) throw InputError("sinter law: Z must be in [0, 20]");
  Material m;
  m.dihedral_psi_deg = o.psi_deg;
  // pair_mean with z_i = z_j = Z: the law's Z is Z itself
  const ModelOptions opt = campaign::simulation_params_from_json(
      {{"model",
        {{"table_extrapolation", o.extrapolation}, {"branch_switch", o.branch_switch}, {"z_extrapolation_branch", o.z_branch}}}},
      "sinter law --extrapolation/--branch-switch/--z-extrapolation-branch").model;
  const auto& tables = shipped_equilibrium_surfaces(o.psi_deg);
  const ContactLaw law = ContactLaw::at(m, opt, tables, 1500, 6);
  const double R = 1;  // X and Fhat are dimensionless; any radius gives the same numbers
  std::printf("z,s,porosity_bcc,weight,X,Fhat,out_of_range\n");
  for (double z : o.z)
    for (int k = 0; k < o.points; ++k) {
      const double s = o.s_min + (o.s_max - o.s_min) * k / (o.points - 1);
      const ContactCoefficients c = law.evaluate(R, R, s * R, z, z);
      // The paper's porosity of a bcc array at centre distance s (psi60-README.md).
      const double porosity = 1 - kPi * std::sqrt(3.0) / (s * s * s);
      std::printf("%g,%.6f,%.6f,%.6f,%.8g,%.8g,%d\n", z, s, porosity, z_blend_weight(z), c.neck_ratio,
                  c.sintering_force_N / (m.surface_energy_J_m2 * R), c.out_of_range ? 1 : 0);
    }
}
}  // namespace

void register_law(CLI::App& app) {
  auto o = std::make_shared<LawOptions>();
  auto* c = app.add_subcommand("law", "The contact law X(s, Z) and Fhat(s, Z) for equal spheres, as CSV");
  c->add_option("--z", o->z, "Coordination numbers")->delimiter(',');
  c->add_option("--s-min", o->s_min, "Smallest s = d/R");
  c->add_option("--s-max", o->s_max, "Largest s");
  c->add_option("--points", o->points, "Points per Z");
  c->add_option("--psi", o->psi_deg, "Half dihedral angle in degrees (a shipped table)");
  c->add_option("--extrapolation", o->extrapolation, "Outside the trusted ranges: linear or hold_force");
  c->add_option("--branch-switch", o->branch_switch, "Between closed- and open-pore branches: ramp or jump");
  c->add_option("--z-extrapolation-branch", o->z_branch,
                 "Z outside [6, 8], the lattice at negative weight: open_pores or switched");
  c->callback([o] { run_law(*o); });
}

}  // namespace sinter::app
