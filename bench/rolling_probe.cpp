// What a resistance to relative rotation at the necks would do to the first solve (issue 11,
// benchmarks 27): MODEL.md's contact law has none, so near Z = 4 the network's rolling
// mechanisms are resisted only by the drag, and block-Jacobi CG crawls through them. The probe
// adds, per contact, a viscosity on w_j - w_i: rolling eta_r (I - n n^T), twisting eta_tw n n^T,
// with eta_r = zeta eta_n x^2 / 4 and eta_tw = zeta eta_t x^2 / 2 (x the neck radius: a viscous
// disc bent or twisted), and solves from zero by block-Jacobi CG (the solver's stopping rule,
// |r| <= tol |b|). Prints iterations and the box rate against zeta = 0 (the answer's change).
//   rolling_probe PACKING [tol=1e-3] [zetas=0,0.01,0.1,1]
// Not a solver feature: a model change is MODEL.md's to make.
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/SparseCore>

#include "probe_system.hpp"

using namespace sinter;

namespace {
struct Rolling {
  const QuasiStaticSystem* sys;
  std::vector<double> eta_r, eta_tw;  // per contact
  std::vector<Eigen::Matrix<double, 6, 6>> pinv;

  // y += R q (rotations only).
  void add(const double* q, double* y) const {
    const auto& rows = sys->rows();
    for (std::size_t c = 0; c < rows.size(); ++c) {
      const ContactRow& r = rows[c];
      const Eigen::Vector3d n(r.nx, r.ny, r.nz);
      const Eigen::Vector3d dw = Eigen::Map<const Eigen::Vector3d>(q + 6 * r.j + 3) -
                                 Eigen::Map<const Eigen::Vector3d>(q + 6 * r.i + 3);
      const double dn = dw.dot(n);
      const Eigen::Vector3d t = eta_r[c] * (dw - dn * n) + eta_tw[c] * dn * n;
      Eigen::Map<Eigen::Vector3d>(y + 6 * r.i + 3) -= t;
      Eigen::Map<Eigen::Vector3d>(y + 6 * r.j + 3) += t;
    }
  }
};
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return std::fprintf(stderr, "usage: rolling_probe PACKING [tol] [zetas]\n"), 2;
  const Configuration cfg = read_configuration(argv[1]);
  const double tol = argc > 2 ? std::atof(argv[2]) : 1e-3;
  std::vector<double> zetas;
  std::stringstream ss(argc > 3 ? argv[3] : "0,0.01,0.1,1");
  for (std::string item; std::getline(ss, item, ',');) zetas.push_back(std::atof(item.c_str()));
  SimulationParams p;
  bench::ProbeSystem ps;
  bench::assemble_probe(cfg, p, p.temperature.start_K, 1, ps);
  const QuasiStaticSystem& sys = ps.sys;
  const int n = sys.particles();
  const Eigen::Index dofs = sys.dofs();
  std::printf("packing %s N %d Z %.3f contacts %zu tol %g\n", argv[1], n, ps.mean_z, ps.contacts.size(), tol);

  // K's diagonal blocks, from the particle block (lower triangle, column-major).
  Eigen::SparseMatrix<double> K;
  sys.particle_block(K);
  std::vector<Eigen::Matrix<double, 6, 6>> kii(n, Eigen::Matrix<double, 6, 6>::Zero());
  for (int col = 0; col < K.outerSize(); ++col)
    for (Eigen::SparseMatrix<double>::InnerIterator it(K, col); it; ++it) {
      const int pi = col / 6;
      if (it.row() / 6 != pi) continue;
      kii[pi](it.row() % 6, col % 6) = kii[pi](col % 6, it.row() % 6) = it.value();
    }

  double edot0 = 0;
  for (double zeta : zetas) {
    Rolling R{&sys, {}, {}, {}};
    const auto& rows = sys.rows();
    for (std::size_t c = 0; c < rows.size(); ++c) {
      const ContactRow& r = rows[c];
      const double rs = ContactLaw::effective_radius(cfg.radius_m[r.i], cfg.radius_m[r.j]);
      const double x = sys.neck_ratio()[c] * rs;
      R.eta_r.push_back(zeta * r.eta_n * x * x / 4);
      R.eta_tw.push_back(zeta * r.eta_t * x * x / 2);
    }
    std::vector<Eigen::Matrix<double, 6, 6>> blocks = kii;
    for (std::size_t c = 0; c < rows.size(); ++c) {
      const Eigen::Vector3d nv(rows[c].nx, rows[c].ny, rows[c].nz);
      const Eigen::Matrix3d P = R.eta_r[c] * (Eigen::Matrix3d::Identity() - nv * nv.transpose()) +
                                R.eta_tw[c] * nv * nv.transpose();
      blocks[rows[c].i].bottomRightCorner<3, 3>() += P;
      blocks[rows[c].j].bottomRightCorner<3, 3>() += P;
    }
    for (auto& b : blocks) b = b.inverse().eval();

    // Block-Jacobi PCG from zero.
    const Eigen::VectorXd& b = sys.rhs();
    Eigen::VectorXd x = Eigen::VectorXd::Zero(dofs), r = b, z(dofs), pv(dofs), ap(dofs);
    auto precondition = [&](const Eigen::VectorXd& in, Eigen::VectorXd& out) {
      for (int i = 0; i < n; ++i) out.segment<6>(6 * i) = blocks[i] * in.segment<6>(6 * i);
      out[dofs - 1] = sys.box_preconditioner() * in[dofs - 1];
    };
    precondition(r, z);
    pv = z;
    double rz = r.dot(z);
    const double bnorm = b.norm();
    int it = 0;
    const auto t0 = bench::Clock::now();
    while (r.norm() > tol * bnorm && it < 100000) {
      sys.apply(pv.data(), ap.data());
      R.add(pv.data(), ap.data());
      const double alpha = rz / pv.dot(ap);
      x += alpha * pv;
      r -= alpha * ap;
      precondition(r, z);
      const double rz_new = r.dot(z);
      pv = z + (rz_new / rz) * pv;
      rz = rz_new;
      ++it;
    }
    const double edot = x[dofs - 1];
    if (zeta == zetas.front()) edot0 = edot;
    std::printf("zeta %g iterations %d solve_s %.3f box_rate %.6e relative_to_first %.4f\n", zeta, it,
                bench::seconds_since(t0), edot, edot / edot0);
  }
  return 0;
}
