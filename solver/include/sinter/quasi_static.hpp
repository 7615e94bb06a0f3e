#pragma once
// The quasi-static (inertia-free) system of MODEL.md section 7: minimise
//   Phi = 1/2 sum_c (eta_n v_n^2 + eta_t |v_t|^2) + sum_c F_a v_n + 3 V p edot
// over q = (u_0, omega_0, ..., u_{N-1}, omega_{N-1}, edot): K q = b with K sparse symmetric PSD.
// K is applied matrix-free (contact pass + per-particle gather, race-free and deterministic for
// any thread count); the preconditioner is block-Jacobi (6x6 per particle) or plain Jacobi.
#include <Eigen/Core>
#include <vector>

#include "sinter/contact_law.hpp"
#include "sinter/neighbor_list.hpp"

namespace sinter {

struct ContactRow {
  int i, j;
  double nx, ny, nz;   // unit normal from i to j
  double len;          // centre distance r_ij (branch-vector length)
  double ai, aj;       // centre-to-contact-plane distances
  double eta_n, eta_t;
};

enum class Preconditioner { block_jacobi, jacobi };

class QuasiStaticSystem {
 public:
  // Builds contact rows, the right-hand side and the preconditioner. `z` holds per-particle
  // coordination numbers. `drag_rel` is the background drag relative to the mean eta_n.
  void assemble(const std::vector<ContactGeometry>& contacts, const std::vector<double>& radius,
                const std::vector<int>& z, const ContactLaw& law, double volume_m3,
                double pressure_Pa, double drag_rel, Preconditioner pc, int threads);

  int particles() const { return n_; }
  Eigen::Index dofs() const { return 6 * static_cast<Eigen::Index>(n_) + 1; }
  void apply(const double* q, double* y) const;          // y = K q
  void precondition(const double* r, double* z) const;   // z = P^-1 r
  const Eigen::VectorXd& rhs() const { return b_; }
  const std::vector<ContactRow>& rows() const { return rows_; }
  const std::vector<double>& sintering_force() const { return fa_; }
  const std::vector<double>& neck_ratio() const { return neck_; }

  // Contact-point relative velocity v_rel of contact c (including the affine part).
  Vec3 relative_velocity(std::size_t c, const double* q) const;
  // Net force and torque on every particle for solution q (the residual of the balance).
  void particle_forces(const double* q, std::vector<Vec3>& force, std::vector<Vec3>& torque) const;

  long out_of_range = 0;       // law evaluations outside the trusted table range (this assembly)
  double mean_eta_n = 0, drag = 0, drag_box = 0;
  int singular_particle = -1;  // first particle whose preconditioner block is not invertible
  int threads = 1;

 private:
  int n_ = 0;
  std::vector<ContactRow> rows_;
  std::vector<double> fa_, neck_;
  std::vector<int> inc_start_, inc_;     // per-particle incidence: contact index, sign bit = j side
  std::vector<double> r2_;               // radius squared (rotational drag)
  std::vector<Eigen::Matrix<double, 6, 6>> pinv_;  // inverted diagonal blocks
  double pinv_box_ = 0;
  Eigen::VectorXd b_;
  mutable std::vector<double> w_, e_part_;  // scratch of apply(): per-contact D v_rel
};

struct SolveReport {
  int iterations = 0;
  double residual = 0;  // relative
  bool converged = false;
  bool finite = true;
};

// Preconditioned conjugate gradient (Eigen) on the matrix-free operator, warm-started from q.
SolveReport solve(const QuasiStaticSystem& sys, Eigen::VectorXd& q, double tolerance,
                  int max_iterations);

}  // namespace sinter
