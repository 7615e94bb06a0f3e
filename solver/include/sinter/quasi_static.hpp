#pragma once
// The quasi-static (inertia-free) system of MODEL.md section 7: minimise
//   Phi = 1/2 sum_c (eta_n v_n^2 + eta_t |v_t|^2) + sum_c F_a v_n + 3 V p edot
// over q = (u_0, omega_0, ..., u_{N-1}, omega_{N-1}, edot): K q = b with K sparse symmetric PSD.
// K is applied matrix-free (contact pass + per-particle gather, race-free and deterministic for
// any thread count); the preconditioner is block-Jacobi (6x6 per particle), plain Jacobi or the
// block incomplete factorisation on the contact pattern (incomplete_cholesky).
#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <array>
#include <vector>

#include "sinter/contact_law.hpp"
#include "sinter/neighbor_list.hpp"

namespace sinter {

// One contact's row of K: 64 bytes, one cache line (the law pass writes it, each CG iteration
// reads it).
struct alignas(64) ContactRow {
  int i, j;
  double nx, ny, nz;   // unit normal from i to j
  double ai, aj;       // centre-to-contact-plane distances
  double eta_n, eta_t;
  double len() const { return ai + aj; }  // centre distance r_ij (branch-vector length)
};

// The law pass's code: automatic takes the widest the CPU has (AVX-512, AVX2+FMA, baseline x86-64).
enum class LawKernel { automatic, baseline, avx2, avx512 };

class QuasiStaticSystem {
 public:
  // Builds contact rows, the right-hand side and the preconditioner. `z` holds per-particle
  // coordination numbers. `drag_rel` is the background drag relative to the mean eta_n.
  void assemble(const std::vector<ContactGeometry>& contacts, const std::vector<double>& radius,
                const std::vector<int>& z, const ContactLaw& law, double volume_m3,
                double pressure_Pa, double drag_rel, Preconditioner pc, int threads);
  // The three stages of assemble, in this order (public for the benchmarks' breakdown):
  // (1) law pass: contact rows, F_a, c/R*, mean eta_n, drag, the box-row sums;
  void assemble_law(const std::vector<ContactGeometry>& contacts, const std::vector<double>& radius,
                    const std::vector<int>& z, const ContactLaw& law, double drag_rel, int threads);
  // (2) incidence lists and the right-hand side;
  void assemble_incidence_rhs(const std::vector<double>& radius, double volume_m3,
                              double pressure_Pa, double drag_rel);
  // (3) preconditioner: diagonal blocks accumulated per particle and inverted.
  void assemble_preconditioner(Preconditioner pc);

  int particles() const { return n_; }
  Eigen::Index dofs() const { return 6 * static_cast<Eigen::Index>(n_) + 1; }
  void apply(const double* q, double* y) const;          // y = K q
  void precondition(const double* r, double* z) const;   // z = P^-1 r
  // The particle block of K (6N x 6N: contacts and drag, not the box unknown), lower triangle,
  // column-major; its pattern depends on the contact set only.
  void particle_block(Eigen::SparseMatrix<double>& K) const;
  double box_preconditioner() const { return pinv_box_; }  // 1 / K_box,box
  const Eigen::VectorXd& rhs() const { return b_; }
  const std::vector<ContactRow>& rows() const { return rows_; }
  const std::vector<double>& sintering_force() const { return fa_; }
  const std::vector<double>& neck_ratio() const { return neck_; }

  // Contact-point relative velocity v_rel of contact c (including the affine part).
  Vec3 relative_velocity(std::size_t c, const double* q) const;
  // Net force and torque on every particle for solution q (the residual of the balance).
  void particle_forces(const double* q, std::vector<Vec3>& force, std::vector<Vec3>& torque) const;

  long out_of_range = 0;       // law evaluations outside the trusted table range (this assembly)
  OutOfRangeClasses out_of_range_classes;  // the same by where s lies; total() == out_of_range
  // The rotations' drag relative to the mean eta_n (times r_i^2); they get the larger of this and
  // drag_rel (set before assemble; 0: drag_rel alone, as before model version 7).
  double rotational_drag_rel = 0;
  double mean_eta_n = 0, drag = 0, drag_rot = 0, drag_box = 0;  // drag_rot: times r_i^2
  int singular_particle = -1;  // first particle whose preconditioner block is not invertible
  // incomplete_cholesky: rows whose modified pivot was not positive definite and kept K's own
  // diagonal block instead (this assembly).
  long ic_fallback_rows = 0;
  // incomplete_cholesky: particles per independent range (couplings across ranges are dropped,
  // so ranges can be factorised and solved in parallel, the same for any thread count).
  int ic_range = 32768;
  int threads = 1;
  LawKernel law_kernel = LawKernel::automatic;

 private:
  int n_ = 0;
  std::vector<ContactRow> rows_;
  std::vector<double> fa_, neck_;
  std::vector<int> inc_start_, inc_;     // per-particle incidence: contact index, sign bit = j side
  std::vector<double> r2_;               // radius squared (rotational drag)
  std::vector<Eigen::Matrix<double, 6, 6>> pinv_;  // inverted diagonal blocks
  std::vector<Eigen::Matrix<double, 6, 6>> dinv_;  // incomplete_cholesky: inverted modified pivots
  bool ic_ = false;
  void factor_incomplete();
  void precondition_incomplete(const double* r, double* z) const;
  double pinv_box_ = 0;
  double box_diag_ = 0, box_rhs_ = 0;
  std::vector<std::array<double, 2>> zw_;  // (Z, blend weight) by z_i + z_j
  std::vector<int> fill_;                  // scratch of the incidence build
  bool z_counts_ = false;                  // inc_start_ set from z by the law pass
  bool fill_incidence_rhs();               // false (and b_ partial) if the counts were wrong
  Eigen::VectorXd b_;
  mutable std::vector<double> w_, e_part_;  // scratch of apply(): per-contact D v_rel
};

namespace detail {
// Inverse of the symmetric 6x6 block [A C; C^T D] (A, D symmetric 3x3) by its 3x3 structure:
// A^-1 and the Schur complement S = D - C^T A^-1 C, both by cofactors. Returns false (out
// untouched) unless the block is positive definite with every Cholesky pivot of its
// unit-diagonal scaling (order A, then S) above pivot_floor.
bool invert_spd_block(const Eigen::Matrix3d& A, const Eigen::Matrix3d& C, const Eigen::Matrix3d& D,
                      Eigen::Matrix<double, 6, 6>& out, double pivot_floor = 1e-12);
// The pivot floor for a block whose diagonal holds drag_u (translations) and drag_w (rotations)
// of background drag: 1e-12 without drag; with drag, half the smallest pivot the drag alone
// guarantees when that is smaller (a stiff contact's twist or roll on a Z <= 2 particle, which
// only the drag resists, is then regular), but never below 1e-15 (round-off would dominate).
double block_pivot_floor(const Eigen::Matrix3d& A, const Eigen::Matrix3d& D, double drag_u, double drag_w);
}  // namespace detail

struct SolveReport {
  int iterations = 0;
  double residual = 0;  // relative
  bool converged = false;
  bool finite = true;
};

// Subtracts the mean particle translation from q (6 unknowns per particle, n particles, then
// the box): the null mode of K without drag.
void remove_mean_translation(Eigen::VectorXd& q, int n);

class ParticlePreconditioner;
// Preconditioned conjugate gradient (Eigen) on the matrix-free operator, warm-started from q.
// The preconditioner is `direct` (on the particle unknowns; the box keeps its diagonal) when
// given and ready for this system's size, else the system's.
SolveReport solve(const QuasiStaticSystem& sys, Eigen::VectorXd& q, double tolerance,
                  int max_iterations, const ParticlePreconditioner* direct = nullptr);

}  // namespace sinter
