// The fast matrix-free quasi-static system against the dense reference assembly (same contacts,
// same law), on random log-normal packings, for every law option.
#include <gtest/gtest.h>

#include <random>

#include "sinter/cholesky_preconditioner.hpp"
#include "sinter/neighbor_list.hpp"
#include "sinter/quasi_static.hpp"
#include "sinter/reference.hpp"
#include "support/lattices.hpp"

using namespace sinter;

namespace {

struct Case {
  const char* name;
  ModelOptions model;
  double rotational_drag = 0;  // relative; the rotations get max(drag, this)
};

ModelOptions opts(ContactZ cz, SizeMapping sm, TangentialLaw tl, ModelVariant v = ModelVariant::variable_z) {
  ModelOptions o;
  o.contact_z = cz;
  o.size_mapping = sm;
  o.tangential_law = tl;
  o.variant = v;
  return o;
}

class ReferenceAssembly : public ::testing::TestWithParam<Case> {};

TEST_P(ReferenceAssembly, MatrixFreeEqualsDense) {
  const Configuration c = test::contact_packing(80, 75e-9, 0.3, 0.3, 7);
  const auto contacts = brute_force_contacts(c.position_m, c.radius_m, c.box_m, 1.008);
  ASSERT_GT(contacts.size(), 30u);
  Material mat;
  const ContactLaw law = ContactLaw::at(mat, GetParam().model, shipped_equilibrium_surfaces(), 1500,
                                        2.0 * contacts.size() / c.size());
  const double V = std::pow(c.box_m, 3), p = 1e5, drag = 1e-3;
  const auto z = reference::coordination(contacts, c.size());
  QuasiStaticSystem sys;
  sys.rotational_drag_rel = GetParam().rotational_drag;
  sys.assemble(contacts, c.radius_m, z, law, V, p, drag, Preconditioner::block_jacobi, 2);
  const reference::DenseSystem ref =
      reference::assemble(contacts, c.radius_m, law, V, p, drag, GetParam().rotational_drag);
  ASSERT_EQ(sys.dofs(), ref.K.rows());

  // Right-hand side: relative 1e-13 of its norm (round-off of different summation orders).
  EXPECT_LE((sys.rhs() - ref.b).norm(), 1e-13 * ref.b.norm());

  // Operator: K q for random q with physically scaled entries (m/s, rad/s, 1/s).
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 5; ++trial) {
    Eigen::VectorXd q(sys.dofs());
    for (Eigen::Index k = 0; k < q.size(); ++k) q[k] = u(rng) * ((k % 6 < 3) ? 1e-11 : 1e-4);
    q[q.size() - 1] = u(rng) * 1e-4;
    Eigen::VectorXd y(sys.dofs());
    sys.apply(q.data(), y.data());
    const Eigen::VectorXd y_ref = ref.K * q;
    EXPECT_LE((y - y_ref).norm(), 1e-12 * y_ref.norm()) << "trial " << trial;
  }

  // Solution: CG (tolerance 1e-12) against a dense LDLT solve, relative 1e-8 in the velocities.
  Eigen::VectorXd q = Eigen::VectorXd::Zero(sys.dofs());
  const SolveReport rep = solve(sys, q, 1e-12, 5000);
  ASSERT_TRUE(rep.converged) << rep.residual;
  Eigen::VectorXd q_ref = ref.K.ldlt().solve(ref.b);
  // Both solutions are free of mean translation (the CG projects it; drag makes K regular).
  EXPECT_LE((q - q_ref).norm(), 1e-8 * q_ref.norm());

  // Balance: net force on every particle from the law is balanced by the drag only, and the
  // total force vanishes to round-off (relative 1e-10 of the largest contact force).
  std::vector<Vec3> f, tq;
  sys.particle_forces(q.data(), f, tq);
  Vec3 total = Vec3::Zero();
  double fmax = 0;
  for (double fa : sys.sintering_force()) fmax = std::max(fmax, std::abs(fa));
  for (std::size_t i = 0; i < f.size(); ++i) {
    total += f[i];
    // Contact forces balance the drag force zeta u (MODEL.md section 7); 1e-8 of the largest
    // sintering force (the CG residual is 1e-12 relative).
    const Vec3 drag_force = sys.drag * q.segment<3>(6 * i);
    EXPECT_LE((f[i] - drag_force).norm(), 1e-8 * fmax) << "particle " << i;
  }
  EXPECT_LE(total.norm(), 1e-10 * fmax);

  // The sparse particle block (the Cholesky preconditioner's matrix) is the dense reference's
  // top-left 6N x 6N block: relative 1e-13 of its norm (summation order).
  Eigen::SparseMatrix<double> Kp;
  sys.particle_block(Kp);
  const Eigen::Index n6 = sys.dofs() - 1;
  const Eigen::SparseMatrix<double> Kfull = Kp.selfadjointView<Eigen::Lower>();
  const Eigen::MatrixXd Kd = Eigen::MatrixXd(Kfull);
  EXPECT_LE((Kd - ref.K.topLeftCorner(n6, n6)).norm(), 1e-13 * ref.K.topLeftCorner(n6, n6).norm());

  // CG with the Cholesky preconditioner: the same solution as the dense solve (relative 1e-8
  // at tolerance 1e-12, as above), in a handful of iterations (exact on the particle block, the
  // box unknown's coupling is rank two: at most ~4 iterations in exact arithmetic).
  CholeskyPreconditioner chol;
  ASSERT_TRUE(chol.factorize(sys));
  Eigen::VectorXd qc = Eigen::VectorXd::Zero(sys.dofs());
  const SolveReport rc = solve(sys, qc, 1e-12, 5000, &chol);
  ASSERT_TRUE(rc.converged) << rc.residual;
  EXPECT_LE(rc.iterations, 8);
  EXPECT_LT(rc.iterations, rep.iterations);
  EXPECT_LE((qc - q_ref).norm(), 1e-8 * q_ref.norm());
}

INSTANTIATE_TEST_SUITE_P(
    LawOptions, ReferenceAssembly,
    ::testing::Values(
        Case{"pair_mean_overlap_martin", opts(ContactZ::pair_mean, SizeMapping::overlap, TangentialLaw::martin)},
        Case{"global_mean_literal_scaled", opts(ContactZ::global_mean, SizeMapping::paper_literal, TangentialLaw::scaled_normal)},
        Case{"fixed", opts(ContactZ::fixed, SizeMapping::overlap, TangentialLaw::martin)},
        Case{"constant_z8", opts(ContactZ::pair_mean, SizeMapping::overlap, TangentialLaw::martin, ModelVariant::constant_z8)},
        // 50x the translational drag on the rotations: every check above sees it (the rotational
        // diagonal of the operator, the solve, the particle block and its factor).
        Case{"rotational_drag", opts(ContactZ::pair_mean, SizeMapping::overlap, TangentialLaw::martin), 5e-2}),
    [](const auto& info) { return std::string(info.param.name); });

}  // namespace
