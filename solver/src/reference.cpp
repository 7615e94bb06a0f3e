#include "sinter/reference.hpp"

#include <algorithm>

namespace sinter::reference {

std::vector<int> coordination(const std::vector<ContactGeometry>& contacts, std::size_t n) {
  std::vector<int> z(n, 0);
  for (const auto& c : contacts) ++z[c.i], ++z[c.j];
  return z;
}

DenseSystem assemble(const std::vector<ContactGeometry>& contacts, const std::vector<double>& radius,
                     const ContactLaw& law, double volume_m3, double pressure_Pa, double drag_rel,
                     double rotational_drag_rel) {
  const int n = static_cast<int>(radius.size());
  const int m = 6 * n + 1;
  const std::vector<int> z = coordination(contacts, radius.size());
  DenseSystem s{Eigen::MatrixXd::Zero(m, m), Eigen::VectorXd::Zero(m)};
  double eta_sum = 0, box_diag = 0;
  for (const ContactGeometry& g : contacts) {
    const double ri = radius[g.i], rj = radius[g.j];
    const ContactCoefficients k = law.evaluate(ri, rj, g.rij, z[g.i], z[g.j]);
    const Vec3 n = g.d / g.rij;
    const double ai = std::clamp((g.rij * g.rij + ri * ri - rj * rj) / (2 * g.rij), 0.0, g.rij), aj = g.rij - ai;
    // v_rel = edot r_ij n + u_j - u_i - (a_i w_i + a_j w_j) x n;  -(a w) x n = a [n]x w.
    Eigen::Matrix3d nx;
    nx << 0, -n.z(), n.y(), n.z(), 0, -n.x(), -n.y(), n.x(), 0;
    Eigen::MatrixXd B = Eigen::MatrixXd::Zero(3, m);
    B.block<3, 3>(0, 6 * g.i) = -Eigen::Matrix3d::Identity();
    B.block<3, 3>(0, 6 * g.i + 3) = ai * nx;
    B.block<3, 3>(0, 6 * g.j) = Eigen::Matrix3d::Identity();
    B.block<3, 3>(0, 6 * g.j + 3) = aj * nx;
    B.col(m - 1) = g.rij * n;
    const Eigen::Matrix3d D = k.eta_n * n * n.transpose() +
                              k.eta_t * (Eigen::Matrix3d::Identity() - n * n.transpose());
    s.K += B.transpose() * D * B;
    s.b -= k.sintering_force_N * B.transpose() * n;
    eta_sum += k.eta_n;
    box_diag += k.eta_n * g.rij * g.rij;
  }
  s.b[m - 1] -= 3 * volume_m3 * pressure_Pa;
  const double drag = contacts.empty() ? 0 : drag_rel * eta_sum / contacts.size();
  const double drag_rot = contacts.empty() ? 0 : std::max(drag_rel, rotational_drag_rel) * eta_sum / contacts.size();
  for (int i = 0; i < n; ++i)
    for (int d = 0; d < 3; ++d) {
      s.K(6 * i + d, 6 * i + d) += drag;
      s.K(6 * i + 3 + d, 6 * i + 3 + d) += drag_rot * radius[i] * radius[i];
    }
  s.K(m - 1, m - 1) += drag_rel * box_diag;
  return s;
}

}  // namespace sinter::reference
