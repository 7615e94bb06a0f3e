#include "sinter/simulation.hpp"

#include "simulation_impl.hpp"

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
  if (o.table_extrapolation != TableExtrapolation::linear) w.put_string("table_extrapolation=hold_force");  // only when on
  if (o.branch_switch != BranchSwitch::ramp) w.put_string("branch_switch=jump");
  if (o.z_extrapolation_branch != ZExtrapolationBranch::open_pores) w.put_string("z_extrapolation_branch=switched");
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
  if (q.start_rates != StartRates::solved) w.put_string("start_rates=predicted");  // hashed only when on
  if (q.error_contacts != ErrorContacts::not_held) w.put_string("error_contacts=all");
  w.put(q.rotational_drag);  // always: a checkpoint of model version 6 had background_drag on the rotations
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
  if (!(p.quasi_static.rotational_drag >= 0)) throw InputError("parameters: quasi_static.rotational_drag must be >= 0");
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
  if (p.quasi_static.start_rates == StartRates::predicted && p.quasi_static.step_control != StepControl::error)
    throw InputError("parameters: quasi_static.start_rates 'predicted' needs step_control 'error'");
  if (p.stop.density <= 0 && p.stop.time_s <= 0 && p.stop.steps <= 0)
    throw InputError("parameters: no stop criterion (stop.density, stop.time_s or stop.steps)");
}

std::unique_ptr<TimeScheme> make_time_scheme(const SimulationParams& p) {
  return p.scheme == "explicit" ? make_explicit_scheme() : make_quasi_static_scheme();
}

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
  s.out_of_range_classes = m.out_of_range_classes;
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
