// The quasi-static scheme (MODEL.md section 7): velocities from K q = b at each state, Euler or
// Heun steps set by the fastest contact (strain) or by Heun's embedded error estimate (error).
#include "simulation_impl.hpp"

namespace sinter {

namespace {
class QuasiStaticScheme final : public TimeScheme {
 public:
  bool step(Simulation::Impl& s) const override { return s.quasi_static_step(); }
};
}  // namespace

std::unique_ptr<TimeScheme> make_quasi_static_scheme() { return std::make_unique<QuasiStaticScheme>(); }

bool Simulation::Impl::quasi_static_step() {
  ensure_list();
  const QuasiStaticOptions& o = params.quasi_static;
  if (o.step_control == StepControl::error && o.start_rates == StartRates::predicted && step_count > 0) {
    // q holds the last step's predictor rates; the state is assembled for the observation only.
    if (!assemble_at(x, box, t, o.background_drag)) return false;
  } else if (!evaluate(x, box, t, q)) {
    return false;
  }
  if (!observe_and_continue()) return false;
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

// The local error of a Heun step, its Heun-minus-Euler difference, measured where the law
// sees it: the change dt/2 |v_n2 - v_n1| of each contact's centre distance over its R* (on the
// contacts of the predicted state, whose system is the last assembled), as an RMS over
// contacts (the mean square keeps one fast small contact from setting everyone's step), or
// the box strain dt/2 |edot2 - edot1| doubled (a contact distance is ~2 R*; the density's
// error), whichever is larger. Motions along the network's near-mechanisms, which the CG
// leaves least converged, change no contact distance and do not count. With error_contacts =
// not_held, pairs below the law's hold point are left out of the RMS (the law holds its value
// there; it describes no neck, so it has no distance to get right).
double Simulation::Impl::local_error(const Eigen::VectorXd& q1, const Eigen::VectorXd& q2, double dt) const {
  const auto& rows = sys.rows();
  const bool skip_held = params.quasi_static.error_contacts == ErrorContacts::not_held;
  const double hold = std::min(tables->sc.branches[0].view().hold, tables->bcc.branches[0].view().hold);
  double sum = 0;
  std::size_t counted = 0;
  Eigen::VectorXd dq = q2 - q1;
  for (std::size_t c = 0; c < rows.size(); ++c) {
    const ContactRow& row = rows[c];
    const double rs = ContactLaw::effective_radius(r[row.i], r[row.j]);
    if (skip_held &&
        ContactLaw::normalised_distance(params.model.size_mapping, r[row.i], r[row.j], row.len(), rs) < hold)
      continue;
    const Vec3 n(row.nx, row.ny, row.nz);
    const double dvn = sys.relative_velocity(c, dq.data()).dot(n);
    sum += dvn * dvn / (rs * rs);
    ++counted;
  }
  const double box_error = 2 * std::abs(dq[dq.size() - 1]);
  return 0.5 * dt * std::max(std::sqrt(sum / std::max<std::size_t>(1, counted)), box_error);
}

// Heun with its embedded Euler estimate (q at x is the start velocity). A step whose error
// exceeds the tolerance is redone with a smaller dt. A contact born or lost inside a step is
// seen by the predictor's evaluation (its contact set is that of the predicted positions): its
// jump in the velocities enters the estimate, and a step that crosses many such events at
// once is shrunk like any other step with a large error.
bool Simulation::Impl::error_controlled_step() {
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

}  // namespace sinter
