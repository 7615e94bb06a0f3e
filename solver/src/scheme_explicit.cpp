// The explicit scheme (MODEL.md section 7, "Newton's equations"): velocity Verlet with scaled
// masses on the same system as the quasi-static one.
#include "simulation_impl.hpp"

namespace sinter {

namespace {
class ExplicitScheme final : public TimeScheme {
 public:
  bool step(Simulation::Impl& s) const override { return s.explicit_step(); }
};
}  // namespace

std::unique_ptr<TimeScheme> make_explicit_scheme() { return std::make_unique<ExplicitScheme>(); }

void Simulation::Impl::compute_masses(double dt) {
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
      m.segment<3>(6 * i + 3).setConstant(o.mass_scale * dt * (tc[i] + 3 * sys.drag_rot * r[i] * r[i]));
    }
    m[m.size() - 1] = o.mass_scale * dt * (kbox + sys.drag_box);
  }
  inv_mass.resize(m.size());
  for (Eigen::Index k = 0; k < m.size(); ++k) inv_mass[k] = m[k] > 0 ? 1 / m[k] : 0;
}

// f = b - K qs: the generalised force (minus the gradient of Phi) at velocities qs.
Eigen::VectorXd Simulation::Impl::generalised_force(const Eigen::VectorXd& qs) const {
  Eigen::VectorXd kq(qs.size());
  sys.apply(qs.data(), kq.data());
  return sys.rhs() - kq;
}

// One force evaluation per step (the usual DEM form of velocity Verlet with velocity-dependent
// forces): q holds the latest (half-step) velocities, f = b(x_n) - K(x_n) q,
//   q <- q + dt M^-1 f,   x <- x + dt q.
// For a damping mode lambda of M^-1 K the amplification is 1 - dt lambda: stable for
// dt < 2 / lambda_max (MODEL.md section 7).
bool Simulation::Impl::explicit_step() {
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
  remove_mean_translation(q1, n);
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

}  // namespace sinter
