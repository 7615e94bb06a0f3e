#pragma once
// Reference ("obviously correct, slow") implementation of the quasi-static system: for each
// contact the 3 x (6N+1) matrix B_c of v_rel = B_c q is written out explicitly and
//   K = sum_c B_c^T D_c B_c + drag,   b = -(sum_c F_a B_c^T n + 3 V p e_box),
// assembled densely; drag: drag_rel x mean eta_n on the translations (and x the box row's sum on
// the box), max(drag_rel, rotational_drag_rel) x mean eta_n x r_i^2 on the rotations. The fast
// matrix-free system is tested against it.
#include <Eigen/Dense>
#include <vector>

#include "sinter/contact_law.hpp"
#include "sinter/neighbor_list.hpp"

namespace sinter::reference {

struct DenseSystem {
  Eigen::MatrixXd K;
  Eigen::VectorXd b;
};

DenseSystem assemble(const std::vector<ContactGeometry>& contacts, const std::vector<double>& radius,
                     const ContactLaw& law, double volume_m3, double pressure_Pa, double drag_rel,
                     double rotational_drag_rel = 0);

// Per-particle coordination from a contact list.
std::vector<int> coordination(const std::vector<ContactGeometry>& contacts, std::size_t n);

}  // namespace sinter::reference
