// The block-Jacobi preconditioner of QuasiStaticSystem (3x3-structured 6x6 inverse) against a
// pivoted LDLT of the same blocks, its singular-block detection, and the per-step Z-weight table
// of the law pass against ContactLaw::evaluate.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <limits>
#include <random>
#include <tuple>

#include "sinter/neighbor_list.hpp"
#include "sinter/quasi_static.hpp"
#include "sinter/reference.hpp"
#include "sinter/simulation.hpp"
#include "support/bcc_closed_table.hpp"
#include "support/lattices.hpp"
#include "support/law_sweep.hpp"

using namespace sinter;
using Mat6 = Eigen::Matrix<double, 6, 6>;

namespace {

// The previous solver path: LDLT of the unit-diagonal scaling, solved against the identity.
Mat6 ldlt_inverse(const Mat6& B) {
  const Eigen::Matrix<double, 6, 1> sc = B.diagonal().cwiseSqrt().cwiseInverse();
  const Mat6 Bs = sc.asDiagonal() * B * sc.asDiagonal();
  Eigen::LDLT<Mat6> ldlt(Bs);
  return sc.asDiagonal() * ldlt.solve(Mat6::Identity()) * sc.asDiagonal();
}

bool invert(const Mat6& B, Mat6& out) {
  return detail::invert_spd_block(B.topLeftCorner<3, 3>(), B.topRightCorner<3, 3>(),
                                  B.bottomRightCorner<3, 3>(), out);
}

// The 6x6 preconditioner block of particle i, read back through precondition().
Mat6 pc_block(const QuasiStaticSystem& sys, int i) {
  Mat6 P;
  Eigen::VectorXd e = Eigen::VectorXd::Zero(sys.dofs()), z(sys.dofs());
  for (int k = 0; k < 6; ++k) {
    e.setZero();
    e[6 * i + k] = 1;
    sys.precondition(e.data(), z.data());
    P.col(k) = z.segment<6>(6 * i);
  }
  return P;
}

struct Assembled {
  QuasiStaticSystem sys;
  reference::DenseSystem ref;
  std::vector<ContactGeometry> contacts;
  std::vector<int> z;
};

Assembled assemble_packing(int n, double drag, unsigned seed) {
  Assembled a;
  const Configuration c = test::contact_packing(n, 75e-9, 0.3, 0.3, seed);
  a.contacts = brute_force_contacts(c.position_m, c.radius_m, c.box_m, 1.008);
  a.z = reference::coordination(a.contacts, c.size());
  const ContactLaw law = ContactLaw::at(Material{}, ModelOptions{}, shipped_equilibrium_surfaces(), 1500,
                                        2.0 * a.contacts.size() / c.size());
  const double V = std::pow(c.box_m, 3);
  a.sys.assemble(a.contacts, c.radius_m, a.z, law, V, 1e5, drag, Preconditioner::block_jacobi, 2);
  a.ref = reference::assemble(a.contacts, c.radius_m, law, V, 1e5, drag);
  return a;
}

}  // namespace

TEST(BlockInverse, RandomWellConditionedBlocksMatchLdlt) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0, 1);
  for (int t = 0; t < 200; ++t) {
    Mat6 M;
    for (int r = 0; r < 6; ++r)
      for (int k = 0; k < 6; ++k) M(r, k) = g(rng);
    Mat6 B = M * M.transpose() + 0.5 * Mat6::Identity();
    // Translational and rotational entries differ in scale (~R^2) in the solver's blocks.
    const double s = 1e-7;
    B.bottomRows<3>() *= s;
    B.rightCols<3>() *= s;
    const Mat6 ref = ldlt_inverse(B);
    Eigen::Matrix<double, 6, 1> sc = B.diagonal().cwiseSqrt();
    Mat6 out;
    ASSERT_TRUE(invert(B, out));
    // Compared on the unit-diagonal scaling (entries of the raw inverse differ by 1/s^2):
    // relative 1e-10 (condition numbers here stay below ~1e4).
    const Mat6 d = sc.asDiagonal() * (out - ref) * sc.asDiagonal();
    EXPECT_LE(d.norm(), 1e-10 * (sc.asDiagonal() * ref * sc.asDiagonal()).norm()) << "block " << t;
    EXPECT_EQ(out, out.transpose()) << "block " << t;  // exactly symmetric by construction
  }
}

TEST(BlockInverse, SingularAndIndefiniteBlocksAreRejected) {
  Mat6 out = Mat6::Constant(7);
  EXPECT_FALSE(invert(Mat6::Zero(), out));
  Eigen::Matrix<double, 6, 1> v;
  v << 1, 2, 3, 4, 5, 6;
  EXPECT_FALSE(invert(v * v.transpose(), out));  // rank one
  Mat6 B = Mat6::Identity();
  B(5, 5) = -1;
  EXPECT_FALSE(invert(B, out));
  EXPECT_EQ(out, Mat6::Constant(7));  // untouched when rejected
}

TEST(BlockInverse, SolverBlocksMatchLdltOnPackings) {
  // drag 1e-3: every block well conditioned; relative 1e-10 of the scaled inverse.
  const Assembled a = assemble_packing(80, 1e-3, 7);
  ASSERT_EQ(a.sys.singular_particle, -1);
  for (int i = 0; i < a.sys.particles(); ++i) {
    const Mat6 B = a.ref.K.block<6, 6>(6 * i, 6 * i);
    const Mat6 P = pc_block(a.sys, i);
    const Eigen::Matrix<double, 6, 1> sc = B.diagonal().cwiseSqrt();
    const Mat6 ref = ldlt_inverse(B);
    const Mat6 d = sc.asDiagonal() * (P - ref) * sc.asDiagonal();
    EXPECT_LE(d.norm(), 1e-10 * (sc.asDiagonal() * ref * sc.asDiagonal()).norm()) << "particle " << i;
  }
}

TEST(BlockInverse, NearSingularBlocksInvertAsWellAsLdlt) {
  // Default drag 1e-9: a particle with one contact resists torsion about the normal (and rolling)
  // only through the drag, so its block is conditioned ~1e9-1e11. There no inverse is better than
  // round-off allows: the residual |B P^-1 x - x| / |x| (on the unit-diagonal scaled block, random
  // x) must stay within 10 eps cond(B) (the backward-stability bound; the LDLT path meets it too)
  // and at most 1e-5.
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g(0, 1);
  const double eps = std::numeric_limits<double>::epsilon();
  int near_singular = 0;
  for (unsigned seed : {7u, 8u, 9u}) {
    const Assembled a = assemble_packing(80, 1e-9, seed);
    ASSERT_EQ(a.sys.singular_particle, -1);
    for (int i = 0; i < a.sys.particles(); ++i) {
      const Mat6 B = a.ref.K.block<6, 6>(6 * i, 6 * i);
      if (a.z[i] == 0) continue;
      const Eigen::Matrix<double, 6, 1> sc = B.diagonal().cwiseSqrt();
      const Mat6 Bs = sc.cwiseInverse().asDiagonal() * B * sc.cwiseInverse().asDiagonal();
      const Mat6 P = sc.asDiagonal() * pc_block(a.sys, i) * sc.asDiagonal();  // scaled inverse
      const Mat6 L = sc.asDiagonal() * ldlt_inverse(B) * sc.asDiagonal();
      Eigen::JacobiSVD<Mat6> svd(Bs);
      const double cond = svd.singularValues()(0) / svd.singularValues()(5);
      if (cond > 1e6) ++near_singular;
      for (int t = 0; t < 4; ++t) {
        Eigen::Matrix<double, 6, 1> x;
        for (int k = 0; k < 6; ++k) x[k] = g(rng);
        const double rn = (Bs * (P * x) - x).norm() / x.norm();
        const double rl = (Bs * (L * x) - x).norm() / x.norm();
        const double bound = std::min(10 * eps * cond, 1e-5);
        EXPECT_LE(rn, bound) << "seed " << seed << " particle " << i << " cond " << cond;
        EXPECT_LE(rl, bound) << "seed " << seed << " particle " << i << " cond " << cond;
      }
    }
  }
  EXPECT_GT(near_singular, 0);  // the case this test is about did occur
}

TEST(BlockInverse, ParticleWithoutResistanceIsSingular) {
  // A touching tetrahedron (3 contacts each: every block regular even without drag; one or two
  // contacts leave torsion or rolling free) and a rattler far away. Drag 0: the rattler's block
  // is zero -> singular_particle names it; drag 1e-9 makes every block invertible.
  const double R = 75e-9, d = 1.95 * R;
  Configuration c;
  c.box_m = 20 * R;
  const Vec3 o(4 * R, 4 * R, 4 * R);
  c.position_m = {o, o + Vec3(d, 0, 0), o + Vec3(d / 2, d * std::sqrt(3.0) / 2, 0),
                  o + Vec3(d / 2, d * std::sqrt(3.0) / 6, d * std::sqrt(2.0 / 3)), Vec3(14 * R, 14 * R, 14 * R)};
  c.radius_m.assign(5, R);
  const auto contacts = brute_force_contacts(c.position_m, c.radius_m, c.box_m, 1.008);
  ASSERT_EQ(contacts.size(), 6u);
  const auto z = reference::coordination(contacts, c.size());
  const ContactLaw law = ContactLaw::at(Material{}, ModelOptions{}, shipped_equilibrium_surfaces(), 1500, 12.0 / 5);
  for (Preconditioner pc : {Preconditioner::block_jacobi, Preconditioner::jacobi}) {
    QuasiStaticSystem sys;
    sys.assemble(contacts, c.radius_m, z, law, std::pow(c.box_m, 3), 0, 0.0, pc, 1);
    EXPECT_EQ(sys.singular_particle, 4);
    sys.assemble(contacts, c.radius_m, z, law, std::pow(c.box_m, 3), 0, 1e-9, pc, 1);
    EXPECT_EQ(sys.singular_particle, -1);
  }
  SimulationParams p;
  p.quasi_static.background_drag = 0;
  p.stop.steps = 2;
  Simulation sim(c, p);
  while (sim.step()) {
  }
  EXPECT_EQ(sim.summary().failure, Failure::singular);
  EXPECT_NE(sim.summary().failure_message.find("particle 4 "), std::string::npos) << sim.summary().failure_message;
}

TEST(BlockInverse, StiffContactOfAOneContactParticleIsRegularWithDrag) {
  // Two touching spheres, Z = 1 each: rolling and twist about the normal are resisted by the
  // drag alone, so the smallest scaled pivot is ~2 drag / eta_t. At drag 1e-14 (of the mean
  // eta_n) that is below the fixed 1e-12 floor the blocks used to be held to (what made a Z = 1
  // particle of paper-small setup 4, Z0 = 5, fail at density 0.873), yet the block is SPD: it
  // must be inverted, as well as round-off allows. Without drag (or with drag below round-off)
  // it stays singular.
  const double R = 75e-9;
  Configuration c;
  c.box_m = 20 * R;
  c.position_m = {Vec3(5 * R, 5 * R, 5 * R), Vec3(5 * R + 1.9 * R, 5 * R, 5 * R)};
  c.radius_m.assign(2, R);
  const auto contacts = brute_force_contacts(c.position_m, c.radius_m, c.box_m, 1.008);
  ASSERT_EQ(contacts.size(), 1u);
  const auto z = reference::coordination(contacts, c.size());
  const ContactLaw law = ContactLaw::at(Material{}, ModelOptions{}, shipped_equilibrium_surfaces(), 1500, 1.0);
  const double V = std::pow(c.box_m, 3);
  for (double drag : {0.0, 1e-20}) {
    QuasiStaticSystem sys;
    sys.assemble(contacts, c.radius_m, z, law, V, 0, drag, Preconditioner::block_jacobi, 1);
    EXPECT_GE(sys.singular_particle, 0) << "drag " << drag;
  }
  const double drag = 1e-14;
  QuasiStaticSystem sys;
  sys.assemble(contacts, c.radius_m, z, law, V, 0, drag, Preconditioner::block_jacobi, 1);
  ASSERT_EQ(sys.singular_particle, -1);
  const reference::DenseSystem ref = reference::assemble(contacts, c.radius_m, law, V, 0, drag);
  const double eps = std::numeric_limits<double>::epsilon();
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(0, 1);
  for (int i = 0; i < 2; ++i) {
    const Mat6 B = ref.K.block<6, 6>(6 * i, 6 * i);
    Mat6 out;
    EXPECT_FALSE(invert(B, out)) << "the old fixed floor (1e-12) would reject particle " << i;
    const Eigen::Matrix<double, 6, 1> sc = B.diagonal().cwiseSqrt();
    const Mat6 Bs = sc.cwiseInverse().asDiagonal() * B * sc.cwiseInverse().asDiagonal();
    const Mat6 P = sc.asDiagonal() * pc_block(sys, i) * sc.asDiagonal();
    Eigen::JacobiSVD<Mat6> svd(Bs);
    const double cond = svd.singularValues()(0) / svd.singularValues()(5);
    EXPECT_GT(cond, 1e12);  // the case this test is about
    for (int t = 0; t < 4; ++t) {
      Eigen::Matrix<double, 6, 1> x;
      for (int k = 0; k < 6; ++k) x[k] = g(rng);
      // Backward-stability bound, as in NearSingularBlocksInvertAsWellAsLdlt.
      EXPECT_LE((Bs * (P * x) - x).norm() / x.norm(), 10 * eps * cond) << "particle " << i;
    }
  }
}

// The block incomplete factorisation against its dense definition: D~_i = K_ii - sum over
// lower partners o in i's range of K_io D~_o^-1 K_oi, M = (D~ + L) D~^-1 (D~ + L^T) with L the
// strict lower particle blocks of K within each range, the box on its diagonal. Built from the
// dense reference K (reference::assemble), applied to random vectors: relative 1e-9 (each pivot
// is well conditioned at drag 1e-3; the dense inverse and the sweeps round differently).
TEST(IncompleteCholesky, EqualsItsDenseDefinition) {
  for (int range : {1 << 30, 30}) {  // one range; three ranges of 80 particles
    Assembled a = assemble_packing(80, 1e-3, 11);
    a.sys.ic_range = range;
    a.sys.assemble_preconditioner(Preconditioner::incomplete_cholesky);
    ASSERT_EQ(a.sys.singular_particle, -1);
    ASSERT_EQ(a.sys.ic_fallback_rows, 0);
    const int n = a.sys.particles();
    const Eigen::MatrixXd& K = a.ref.K;
    std::vector<Mat6> dt(n);
    Eigen::MatrixXd L = Eigen::MatrixXd::Zero(6 * n, 6 * n), Dt = L;
    for (int i = 0; i < n; ++i) {
      Mat6 S = K.block<6, 6>(6 * i, 6 * i);
      for (int o = (i / range) * range; o < i; ++o) {
        const Mat6 Kio = K.block<6, 6>(6 * i, 6 * o);
        if (Kio.isZero(0)) continue;
        L.block<6, 6>(6 * i, 6 * o) = Kio;
        S -= Kio * dt[o].inverse() * Kio.transpose();
      }
      dt[i] = S;
      Dt.block<6, 6>(6 * i, 6 * i) = S;
    }
    const Eigen::MatrixXd M = (Dt + L) * Dt.inverse() * (Dt + L).transpose();
    const Eigen::LDLT<Eigen::MatrixXd> Minv(M);
    std::mt19937_64 rng(5);
    std::normal_distribution<double> g(0, 1);
    for (int t = 0; t < 3; ++t) {
      Eigen::VectorXd r(a.sys.dofs()), z(a.sys.dofs());
      for (Eigen::Index k = 0; k < r.size(); ++k) r[k] = g(rng);
      a.sys.precondition(r.data(), z.data());
      const Eigen::VectorXd zref = Minv.solve(r.head(6 * n));
      EXPECT_LE((z.head(6 * n) - zref).norm(), 1e-9 * zref.norm()) << "range " << range << " vector " << t;
      // The box keeps its diagonal (the reference sums K_bb in another order: relative 1e-12).
      EXPECT_NEAR(z[6 * n], r[6 * n] / K(6 * n, 6 * n), 1e-12 * std::abs(r[6 * n] / K(6 * n, 6 * n)));
    }
  }
}

// CG with the incomplete factorisation reaches the block-Jacobi solution (both at relative
// residual 1e-11; drag 1e-3 bounds the condition number, so the solutions agree to 1e-7 of the
// largest velocity), in fewer iterations; and the preconditioner, hence the solve, is the same
// bit for bit on one thread and two.
TEST(IncompleteCholesky, SolvesToTheBlockJacobiSolutionAndIsThreadIndependent) {
  Assembled a = assemble_packing(120, 1e-3, 13);
  a.sys.ic_range = 50;
  Eigen::VectorXd q_bj, q_ic, q_ic2;
  const SolveReport bj = solve(a.sys, q_bj, 1e-11, 100000);
  a.sys.assemble_preconditioner(Preconditioner::incomplete_cholesky);
  const SolveReport ic = solve(a.sys, q_ic, 1e-11, 100000);
  ASSERT_TRUE(bj.converged && ic.converged);
  EXPECT_LE((q_ic - q_bj).cwiseAbs().maxCoeff(), 1e-7 * q_bj.cwiseAbs().maxCoeff());
  EXPECT_LT(ic.iterations, bj.iterations);
  a.sys.threads = 2;
  a.sys.assemble_preconditioner(Preconditioner::incomplete_cholesky);
  const SolveReport ic2 = solve(a.sys, q_ic2, 1e-11, 100000);
  EXPECT_EQ(ic2.iterations, ic.iterations);
  EXPECT_EQ(q_ic2, q_ic);
}

TEST(LawPass, ZWeightTableEqualsEvaluate) {
  // The law pass takes (Z, w) from a per-step table by z_i + z_j: rows must equal a direct
  // ContactLaw::evaluate bit for bit (same operations), for each contact_z option.
  const Configuration c = test::contact_packing(80, 75e-9, 0.3, 0.3, 5);
  const auto contacts = brute_force_contacts(c.position_m, c.radius_m, c.box_m, 1.008);
  const auto z = reference::coordination(contacts, c.size());
  for (ContactZ cz : {ContactZ::pair_mean, ContactZ::global_mean, ContactZ::fixed}) {
    ModelOptions o;
    o.contact_z = cz;
    o.z_fixed = 7.5;
    const ContactLaw law = ContactLaw::at(Material{}, o, shipped_equilibrium_surfaces(), 1500,
                                          2.0 * contacts.size() / c.size());
    QuasiStaticSystem sys;
    sys.law_kernel = LawKernel::baseline;  // the AVX2 kernel differs by round-off (next test)
    sys.assemble(contacts, c.radius_m, z, law, std::pow(c.box_m, 3), 0, 1e-9, Preconditioner::block_jacobi, 2);
    ASSERT_EQ(sys.rows().size(), contacts.size());
    for (std::size_t k = 0; k < contacts.size(); ++k) {
      const ContactGeometry& g = contacts[k];
      const ContactCoefficients e = law.evaluate(c.radius_m[g.i], c.radius_m[g.j], g.rij, z[g.i], z[g.j]);
      EXPECT_EQ(sys.rows()[k].eta_n, e.eta_n) << "contact " << k;  // exact: same operations
      EXPECT_EQ(sys.rows()[k].eta_t, e.eta_t) << "contact " << k;
      EXPECT_EQ(sys.sintering_force()[k], e.sintering_force_N) << "contact " << k;
      EXPECT_EQ(sys.neck_ratio()[k], e.neck_ratio) << "contact " << k;
    }
  }
}

namespace {

// The law pass's kernels, one test case each: a kernel this CPU cannot run is reported as
// skipped, not passed.
std::string kernel_name(LawKernel k) {
  return k == LawKernel::baseline ? "baseline" : k == LawKernel::avx2 ? "avx2" : "avx512";
}
bool cpu_runs(LawKernel k) {
  const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return k == LawKernel::baseline || (avx2 && (k == LawKernel::avx2 || __builtin_cpu_supports("avx512f")));
}
class LawKernelTest : public ::testing::TestWithParam<LawKernel> {
 protected:
  void SetUp() override {
    if (!cpu_runs(GetParam())) GTEST_SKIP() << kernel_name(GetParam()) << ": this CPU lacks its instructions";
  }
};
using VectorLawKernel = LawKernelTest;
using AnyLawKernel = LawKernelTest;
std::string param_name(const ::testing::TestParamInfo<LawKernel>& i) { return kernel_name(i.param); }
// In one array (OutOfRangeClasses::kNames order), so that a mismatch prints all six.
std::array<long, 6> class_counts(const OutOfRangeClasses& c) { return c.counts(); }

}  // namespace

namespace sinter {
void PrintTo(LawKernel k, std::ostream* os) { *os << kernel_name(k); }  // test names: "GetParam() = avx2"
}  // namespace sinter

TEST_P(VectorLawKernel, EqualsBaselineToRoundOff) {
  // The AVX2 and AVX-512 kernels are the same law in 4 and 8 lanes (FMA, lane-wise sums): every output within
  // 1e-13 relative of the baseline kernel, the out-of-range count and its classes exact, NaN
  // geometry NaN. The contacts sweep s over every piece of the tables: held (s < 1.5), linear
  // below, the sc closed- and open-pore branches and their jump, the splines, linear above; 8k + 3
  // of them so the scalar remainder runs too; both size mappings and both tangential laws.
  const LawKernel kernel = GetParam();
  const test::LawSweep sweep = test::law_sweep();  // contact 5: NaN geometry, NaN in both
  const std::vector<double>& radius = sweep.radius;
  const std::vector<int>& z = sweep.z;
  const std::vector<ContactGeometry>& contacts = sweep.contacts;
  for (SizeMapping sm : {SizeMapping::overlap, SizeMapping::paper_literal})
    for (TangentialLaw tl : {TangentialLaw::martin, TangentialLaw::scaled_normal}) {
      ModelOptions o;
      o.size_mapping = sm;
      o.tangential_law = tl;
      const ContactLaw law = ContactLaw::at(Material{}, o, shipped_equilibrium_surfaces(), 1500, 6);
      QuasiStaticSystem a, b;
      a.law_kernel = LawKernel::baseline;
      b.law_kernel = kernel;
      a.assemble_law(contacts, radius, z, law, 1e-9, 1);
      b.assemble_law(contacts, radius, z, law, 1e-9, 1);
      EXPECT_EQ(a.out_of_range, b.out_of_range);
      EXPECT_GT(a.out_of_range, 100);  // the sweep does leave the trusted range
      EXPECT_EQ(class_counts(a.out_of_range_classes), class_counts(b.out_of_range_classes));
      EXPECT_EQ(a.out_of_range_classes.total(), a.out_of_range);
      for (long n : class_counts(a.out_of_range_classes)) EXPECT_GT(n, 0);  // every class, NaN among "other"
      auto near = [](double x, double y, const char* what, std::size_t k) {
        if (std::isnan(x) || std::isnan(y)) {
          EXPECT_TRUE(std::isnan(x) && std::isnan(y)) << what << " contact " << k;
          return;
        }
        EXPECT_NEAR(x, y, 1e-13 * std::abs(x)) << what << " contact " << k;  // round-off
      };
      for (std::size_t k = 0; k < contacts.size(); ++k) {
        const ContactRow &ra = a.rows()[k], &rb = b.rows()[k];
        EXPECT_EQ(ra.i, rb.i);
        EXPECT_EQ(ra.j, rb.j);
        for (auto [x, y, what] : {std::tuple{ra.nx, rb.nx, "nx"}, {ra.ny, rb.ny, "ny"}, {ra.nz, rb.nz, "nz"},
                                  {ra.len(), rb.len(), "len"}, {ra.ai, rb.ai, "ai"}, {ra.aj, rb.aj, "aj"},
                                  {ra.eta_n, rb.eta_n, "eta_n"}, {ra.eta_t, rb.eta_t, "eta_t"},
                                  {a.sintering_force()[k], b.sintering_force()[k], "F_a"},
                                  {a.neck_ratio()[k], b.neck_ratio()[k], "c/R*"}})
          near(x, y, what, k);
      }
      EXPECT_TRUE(std::isnan(b.rows()[5].eta_n));
      EXPECT_TRUE(std::isnan(a.mean_eta_n) && std::isnan(b.mean_eta_n));  // the sums see the NaN
    }
}

INSTANTIATE_TEST_SUITE_P(LawPass, VectorLawKernel, ::testing::Values(LawKernel::avx2, LawKernel::avx512), param_name);

TEST_P(AnyLawKernel, LeverArmsAreClampedToTheCentreDistance) {
  // MODEL.md section 4: a_i = (r^2 + r_i^2 - r_j^2) / 2r within [0, r]. A small sphere sunk into
  // a big one (r_j^2 > r^2 + r_i^2) gets a_i = 0: the neck plane through its centre, so it turns
  // with its host instead of on a lever arm of microns; the mirror case gets a_i = r; a pair the
  // tables describe keeps the formula bit for bit.
  const std::vector<double> radius = {10e-9, 100e-9, 75e-9, 75e-9};
  const std::vector<int> z = {1, 1, 1, 1};
  auto pair = [](int i, int j, double rij) { return ContactGeometry{i, j, Vec3(rij, 0, 0), rij}; };
  const std::vector<ContactGeometry> contacts = {pair(0, 1, 20e-9), pair(1, 0, 20e-9), pair(2, 3, 140e-9), pair(0, 2, 50e-9),
                                                 pair(0, 1, 20e-9), pair(1, 0, 20e-9), pair(2, 3, 140e-9), pair(0, 2, 50e-9),
                                                 pair(0, 1, 20e-9)};  // 9: vector lanes and the remainder
  const ContactLaw law = ContactLaw::at(Material{}, ModelOptions{}, shipped_equilibrium_surfaces(), 1500, 1);
  QuasiStaticSystem sys;
  sys.law_kernel = GetParam();
  sys.assemble_law(contacts, radius, z, law, 1e-9, 1);
  for (std::size_t k = 0; k < contacts.size(); ++k) {
    const ContactRow& r = sys.rows()[k];
    const double rij = contacts[k].rij, ri = radius[contacts[k].i], rj = radius[contacts[k].j];
    const double raw = (rij * rij + ri * ri - rj * rj) / (2 * rij);
    EXPECT_GE(r.ai, 0) << k;
    EXPECT_LE(r.ai, rij) << k;
    EXPECT_DOUBLE_EQ(r.ai + r.aj, rij) << k;
    if (raw < 0) EXPECT_EQ(r.ai, 0) << k;          // sunk small sphere i
    else if (raw > rij) EXPECT_EQ(r.aj, 0) << k;   // sunk small sphere j
    else EXPECT_NEAR(r.ai, raw, 1e-13 * rij) << k;  // unclamped: the formula to round-off
  }
  EXPECT_EQ(sys.rows()[0].ai, 0);   // 10 nm in 100 nm at 20 nm: raw a_i = -237 nm
  EXPECT_EQ(sys.rows()[1].aj, 0);   // the same pair, named the other way round
  EXPECT_NEAR(sys.rows()[2].ai, 70e-9, 1e-21);  // equal spheres: half the distance
}
TEST(OutOfRangeClasses, FullDensityDistancesAreThoseOfTheLattices) {
  // The cell of one grain holds exactly the grain's volume 4 pi / 3 (R = 1): sc a cube of edge s,
  // bcc half a cube of edge 2 s / sqrt 3 (two grains per cube, nearest neighbours at s).
  const double grain = 4 * std::acos(-1.0) / 3;
  EXPECT_NEAR(std::pow(kScFullDensityS, 3), grain, 1e-14);
  EXPECT_NEAR(0.5 * std::pow(2 * kBccFullDensityS / std::sqrt(3.0), 3), grain, 1e-14);
}
TEST_P(AnyLawKernel, OutOfRangeEvaluationsAreClassified) {
  // Hand-placed contacts, one s per case between the tables' own bounds: each out-of-range one
  // in the first class it fits (held, no lattice, below sc, below bcc, above, other), each case alone (9
  // copies: vector lanes and the remainder) and all of them together.
  const ContactLaw law = ContactLaw::at(Material{}, ModelOptions{}, shipped_equilibrium_surfaces(), 1500, 7);
  const SurfaceViews& v = law.views;
  const double hold = v.sc[0].hold, sc_lo = v.sc[0].lo, closed_hi = v.sc[0].hi, jump = shipped_equilibrium_surfaces().sc.s_jump();
  const double open_lo = v.sc[1].lo, sc_hi = v.sc[1].hi, bcc_lo = v.bcc[0].lo, bcc_hi = v.bcc[1].hi;
  const double sc_full = kScFullDensityS, bcc_full = kBccFullDensityS;
  ASSERT_EQ(hold, v.bcc[0].hold);
  // psi60: 1.5 < 1.612 < 1.66 < 1.71 < 1.715 < 1.74 < 1.759 < bcc lo < 2.04 < 2.06, which the cases rely on.
  ASSERT_TRUE(hold < sc_full && sc_full < sc_lo && sc_lo < closed_hi && closed_hi < jump && jump < open_lo &&
              open_lo < bcc_full && bcc_full < bcc_lo && bcc_lo < sc_hi && sc_hi < bcc_hi);
  enum Class { held, no_lattice, below_sc, below_bcc, above, other, none };  // none: in range
  struct Case {
    int pair;  // 0: Z = 6 (sc only), 1: Z = 8 (bcc only), 2: Z = 7 (both, w = 1/2)
    double s;
    Class expected;
  };
  const double nan = std::nan("");
  const std::vector<Case> cases = {
      {0, hold - 0.2, held},
      {0, 0.5 * (hold + sc_full), no_lattice},
      {0, 0.5 * (sc_full + sc_lo), below_sc},
      {0, 0.5 * (sc_lo + closed_hi), none},
      {0, 0.5 * (closed_hi + jump), other},  // sc's gap, closed branch side
      {0, 0.5 * (jump + open_lo), other},    // and open branch side
      {0, 0.5 * (open_lo + sc_hi), none},
      {0, 0.5 * (sc_hi + bcc_hi), above},
      {1, hold - 0.2, held},
      {1, 0.5 * (sc_full + sc_lo), no_lattice},  // below sc's data too, but sc has no weight
      {1, 0.5 * (open_lo + bcc_full), no_lattice},
      {1, 0.5 * (bcc_full + bcc_lo), below_bcc},
      {1, 0.5 * (bcc_lo + sc_hi), none},
      {1, 0.5 * (sc_hi + bcc_hi), none},  // above sc, which has no weight
      {1, bcc_hi + 0.05, above},
      {2, hold - 0.2, held},
      {2, 0.5 * (hold + sc_full), no_lattice},
      {2, 0.5 * (sc_full + sc_lo), no_lattice},  // below sc's data, but past bcc's full density
      {2, 0.5 * (sc_lo + closed_hi), no_lattice},
      {2, 0.5 * (closed_hi + open_lo), no_lattice},  // in sc's gap, past bcc's full density
      {2, 0.5 * (bcc_full + bcc_lo), below_bcc},
      {2, 0.5 * (bcc_lo + sc_hi), none},
      {2, 0.5 * (sc_hi + bcc_hi), above},  // sc above, bcc in range
      {2, bcc_hi + 0.05, above},
      {2, nan, other},
  };
  const double R = 75e-9;
  const std::vector<double> radius(6, R);
  const std::vector<int> z = {6, 6, 8, 8, 7, 7};  // pair_mean: Z of pairs (0, 1), (2, 3), (4, 5)
  auto contact = [&](const Case& c) {
    const double rij = c.s * R;  // overlap mapping, equal spheres: s = r_ij / R
    return ContactGeometry{2 * c.pair, 2 * c.pair + 1, Vec3(rij, 0, 0), rij};
  };
  auto counts = [&](const std::vector<ContactGeometry>& contacts) {
    QuasiStaticSystem sys;
    sys.law_kernel = GetParam();
    sys.assemble_law(contacts, radius, z, law, 1e-9, 1);
    EXPECT_EQ(sys.out_of_range_classes.total(), sys.out_of_range);
    return class_counts(sys.out_of_range_classes);
  };
  std::array<long, 6> all_expected{};
  std::vector<ContactGeometry> all;
  for (std::size_t k = 0; k < cases.size(); ++k) {
    const Case& c = cases[k];
    const ContactGeometry g = contact(c);
    // The case's premise: in range or not as the law itself flags it.
    EXPECT_EQ(law.evaluate(R, R, g.rij, z[g.i], z[g.j]).out_of_range, c.expected != none) << "case " << k;
    std::array<long, 6> expected{};
    if (c.expected != none) expected[c.expected] = 9;
    EXPECT_EQ(counts(std::vector<ContactGeometry>(9, g)), expected) << "case " << k << ", s = " << c.s;
    for (int r = 0; r < 3; ++r) all.push_back(g);
    if (c.expected != none) all_expected[c.expected] += 3;
  }
  EXPECT_EQ(counts(all), all_expected);
}

TEST_P(AnyLawKernel, BccClosedPoreBranchIsReadBelowItsJump) {
  // A table with a bcc closed-pore branch (support/bcc_closed_table.hpp): every kernel reads the
  // branch at s, as ContactLaw::evaluate does (1e-12: the vector kernels differ by round-off),
  // and counts the gap between the branches as `other`, below the closed branch as `below_bcc`.
  const test::TempDir tmp;
  const EquilibriumSurfaces t = load_equilibrium_surfaces(test::table_with_bcc_closed_rows(tmp));
  ModelOptions o;
  o.variant = ModelVariant::constant_z8;
  const ContactLaw law = ContactLaw::at(Material{}, o, t, 1500, 8);
  enum Class { below_bcc = 3, other = 5, none = 6 };
  const double jump = test::kBccClosedJump;
  const std::vector<std::pair<double, int>> cases = {{1.7595, below_bcc}, {1.770, none}, {jump - 0.0015, other},
                                                     {jump + 0.0015, other}, {1.85, none}};
  const double R = 75e-9;
  const std::vector<double> radius(2, R);
  const std::vector<int> z = {8, 8};
  for (const auto& [s, expected] : cases) {
    const std::vector<ContactGeometry> contacts(9, ContactGeometry{0, 1, Vec3(s * R, 0, 0), s * R});
    QuasiStaticSystem sys;
    sys.law_kernel = GetParam();
    sys.assemble_law(contacts, radius, z, law, 1e-9, 1);
    const ContactCoefficients e = law.evaluate(R, R, s * R, 8, 8);
    for (std::size_t k = 0; k < contacts.size(); ++k) {
      EXPECT_NEAR(sys.sintering_force()[k], e.sintering_force_N, 1e-12 * e.sintering_force_N) << "s " << s;
      EXPECT_NEAR(sys.neck_ratio()[k], e.neck_ratio, 1e-12 * e.neck_ratio) << "s " << s;
    }
    std::array<long, 6> want{};
    if (expected != none) want[expected] = 9;
    EXPECT_EQ(class_counts(sys.out_of_range_classes), want) << "s " << s;
  }
  // The closed branch's own value at a knot (not the open branch's extrapolation).
  const double gamma_R = Material{}.surface_energy_J_m2 * R;
  EXPECT_NEAR(law.evaluate(R, R, 1.775 * R, 8, 8).sintering_force_N / gamma_R, 11.2, 1e-9 * 11.2);
  // Between the branches' rows (1.785 and 1.81) the default ramp, u r_open + (1 - u) r_closed
  // with u linear in s, written out here from the two branches; model.branch_switch = jump reads
  // one branch on each side of the midpoint. Every kernel as evaluate (1e-12).
  const SurfaceBranch &closed = t.bcc.branches[0], &open = t.bcc.branches[1];
  ModelOptions oj = o;
  oj.branch_switch = BranchSwitch::jump;
  const ContactLaw jump_law = ContactLaw::at(Material{}, oj, t, 1500, 8);
  for (double s : {1.786, jump - 0.0015, jump + 0.0015, 1.809}) {
    const double u = (s - 1.785) / (1.81 - 1.785);
    const double ramp_F = u * open(s).Fhat + (1 - u) * closed(s).Fhat, ramp_X = u * open(s).X + (1 - u) * closed(s).X;
    const double jump_F = (s >= jump ? open : closed)(s).Fhat;
    for (const auto* l : {&law, &jump_law}) {
      const std::vector<ContactGeometry> contacts(9, ContactGeometry{0, 1, Vec3(s * R, 0, 0), s * R});
      QuasiStaticSystem sys;
      sys.law_kernel = GetParam();
      sys.assemble_law(contacts, radius, z, *l, 1e-9, 1);
      const double want_F = l == &law ? ramp_F : jump_F;
      for (std::size_t k = 0; k < contacts.size(); ++k)
        EXPECT_NEAR(sys.sintering_force()[k] / gamma_R, want_F, 1e-12 * want_F) << "s " << s << (l == &law ? " ramp" : " jump");
      if (l == &law) {
        EXPECT_NEAR(sys.neck_ratio()[0], ramp_X, 1e-12 * ramp_X) << "s " << s;
      }
    }
  }
}

TEST_P(AnyLawKernel, NegativelyWeightedLatticeIsReadOnItsOpenBranch) {
  // model.z_extrapolation_branch = open_pores (default): at Z = 4 (w = -1/2) bcc enters on its
  // open branch below its switch, at Z = 10 (w = 2) sc does; written out here from the branches
  // of the shipped table, every kernel as this (1e-12: the vector kernels differ by round-off).
  const auto& t = shipped_equilibrium_surfaces();
  const ContactLaw law = ContactLaw::at(Material{}, ModelOptions{}, t, 1500, 6);
  const double R = 75e-9, gamma_R = Material{}.surface_energy_J_m2 * R;
  const std::vector<double> radius(2, R);
  for (const auto& [zc, s] : {std::pair{4, 1.79}, {4, 1.805}, {4, 1.76}, {10, 1.70}, {10, 1.716}}) {
    const double w = z_blend_weight(zc);
    const SurfacePoint sc = zc > 8 ? t.sc.branches[1](s) : t.sc(s), bcc = zc < 6 ? t.bcc.branches[1](s) : t.bcc(s);
    const double want_F = sc.Fhat + w * (bcc.Fhat - sc.Fhat), want_X = sc.X + w * (bcc.X - sc.X);
    const std::vector<ContactGeometry> contacts(9, ContactGeometry{0, 1, Vec3(s * R, 0, 0), s * R});
    QuasiStaticSystem sys;
    sys.law_kernel = GetParam();
    sys.assemble_law(contacts, radius, {zc, zc}, law, 1e-9, 1);
    for (std::size_t k = 0; k < contacts.size(); ++k) {
      EXPECT_NEAR(sys.sintering_force()[k] / gamma_R, want_F, 1e-12 * std::abs(want_F)) << "Z " << zc << " s " << s;
      EXPECT_NEAR(sys.neck_ratio()[k], want_X, 1e-12 * want_X) << "Z " << zc << " s " << s;
    }
    EXPECT_GT(want_F, 0) << "Z " << zc << " s " << s;
  }
}

INSTANTIATE_TEST_SUITE_P(LawPass, AnyLawKernel,
                         ::testing::Values(LawKernel::baseline, LawKernel::avx2, LawKernel::avx512), param_name);

TEST(Incidence, CountsFromZOrFromTheRowsGiveTheSameSystem) {
  // The incidence ranges come from z when it counts each particle's contacts; counts with the
  // right sum but the wrong split (or a negative one) must fall back to counting the rows. With
  // a fixed contact Z the law ignores z, so all three systems must agree bit for bit.
  const Configuration c = test::contact_packing(120, 75e-9, 0.3, 0.3, 9);
  const auto contacts = brute_force_contacts(c.position_m, c.radius_m, c.box_m, 1.008);
  const std::vector<int> z = reference::coordination(contacts, c.size());
  int a = 0, b = 1;
  while (z[a] == z[b]) ++b;
  std::vector<int> swapped = z, negative = z;
  std::swap(swapped[a], swapped[b]);
  negative[a] += z[b] + 1, negative[b] = -1;
  ModelOptions o;
  o.contact_z = ContactZ::fixed;
  const ContactLaw law = ContactLaw::at(Material{}, o, shipped_equilibrium_surfaces(), 1500, 6);
  const double V = std::pow(c.box_m, 3);
  QuasiStaticSystem right, wrong, neg;
  right.assemble(contacts, c.radius_m, z, law, V, 0, 1e-9, Preconditioner::block_jacobi, 1);
  wrong.assemble(contacts, c.radius_m, swapped, law, V, 0, 1e-9, Preconditioner::block_jacobi, 1);
  neg.assemble(contacts, c.radius_m, negative, law, V, 0, 1e-9, Preconditioner::block_jacobi, 1);
  const Eigen::VectorXd q = Eigen::VectorXd::Random(right.dofs());
  Eigen::VectorXd y0(right.dofs()), y1(right.dofs()), y2(right.dofs());
  right.apply(q.data(), y0.data());
  wrong.apply(q.data(), y1.data());
  neg.apply(q.data(), y2.data());
  EXPECT_EQ(y0, y1);  // exact: the same incidence, the same order
  EXPECT_EQ(y0, y2);
  EXPECT_EQ(right.rhs(), wrong.rhs());
  EXPECT_EQ(right.rhs(), neg.rhs());
}
