// What a CG stopping rule buys: the first quasi-static solve of a packing by block-Jacobi PCG from
// zero, with, per iteration, the relative residual (today's rule), the Hestenes-Stiefel estimate
// of the relative energy-norm error (delay d), and the true errors against a tight reference
// (tolerance 1e-10): RMS error of the contact normal velocities over the RMS normal velocity, and
// the box rate's relative error. Prints the iteration at which each measure first drops below
// each threshold.
//   cg_probe PACKING.sinp [delay=10] [temperature_C=1150]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "sinter/configuration.hpp"
#include "sinter/contact_law.hpp"
#include "sinter/neighbor_list.hpp"
#include "sinter/params.hpp"
#include "probe_system.hpp"
#include "sinter/quasi_static.hpp"
#include "sinter/tables.hpp"

using namespace sinter;

int main(int argc, char** argv) {
  if (argc < 2) return std::fprintf(stderr, "usage: cg_probe PACKING [delay] [T_C]\n"), 2;
  const Configuration c = read_configuration(argv[1]);
  const int delay = argc > 2 ? std::atoi(argv[2]) : 10;
  const SimulationParams p;
  const double T = argc > 3 ? std::atof(argv[3]) + 273.15 : p.temperature.start_K;
  bench::ProbeSystem ps;
  bench::assemble_probe(c, p, T, 1, ps);
  const double mean_z = ps.mean_z;
  const QuasiStaticSystem& sys = ps.sys;
  std::printf("packing %s N %zu Z %.3f\n", argv[1], c.size(), mean_z);

  Eigen::VectorXd ref;
  solve(sys, ref, 1e-10, 200000);
  const auto& rows = sys.rows();
  auto normal_rates = [&](const Eigen::VectorXd& q) {
    std::vector<double> v(rows.size());
    for (std::size_t k = 0; k < rows.size(); ++k)
      v[k] = sys.relative_velocity(k, q.data()).dot(Vec3(rows[k].nx, rows[k].ny, rows[k].nz));
    return v;
  };
  const std::vector<double> vref = normal_rates(ref);
  double vref2 = 0;
  for (double v : vref) vref2 += v * v;
  const double box_ref = ref[ref.size() - 1];

  // Plain PCG (as Eigen's), with the extra bookkeeping.
  const Eigen::Index m = sys.dofs();
  const Eigen::VectorXd& b = sys.rhs();
  Eigen::VectorXd x = Eigen::VectorXd::Zero(m), r = b, zv(m), d(m), kd(m);
  sys.precondition(r.data(), zv.data());
  d = zv;
  double rz = r.dot(zv);
  const double bnorm = b.norm();
  std::vector<double> terms, rel_res, err_vn, err_box, energy;  // terms[k] = alpha_k r_k.z_k
  for (int k = 0; k < 5000; ++k) {
    // True errors of x_k.
    const std::vector<double> v = normal_rates(x);
    double e2 = 0;
    for (std::size_t i = 0; i < v.size(); ++i) e2 += (v[i] - vref[i]) * (v[i] - vref[i]);
    err_vn.push_back(std::sqrt(e2 / vref2));
    err_box.push_back(std::abs(x[m - 1] - box_ref) / std::abs(box_ref));
    rel_res.push_back(r.norm() / bnorm);
    energy.push_back(x.dot(b));  // -> x^T K x at the solution (from zero: monotone)
    if (rel_res.back() < 1e-9) break;
    sys.apply(d.data(), kd.data());
    const double alpha = rz / d.dot(kd);
    terms.push_back(alpha * rz);
    x += alpha * d;
    r -= alpha * kd;
    sys.precondition(r.data(), zv.data());
    const double rz_new = r.dot(zv);
    d = zv + (rz_new / rz) * d;
    rz = rz_new;
  }
  const int last = static_cast<int>(terms.size());
  // Energy-norm error estimate at k: sum of the next `delay` terms (a lower bound), relative to
  // the energy of the iterate at k + delay (the estimate is known only then).
  std::vector<double> est(last, NAN);
  for (int k = 0; k + delay < last; ++k) {
    double s = 0;
    for (int j = k; j < k + delay; ++j) s += terms[j];
    est[k] = std::sqrt(s / energy[k + delay]);
  }
  // Exact relative energy-norm error (all remaining terms; the iterations ran to 1e-9).
  std::vector<double> exact(last);
  double tail = 0;
  for (int k = last - 1; k >= 0; --k) tail += terms[k], exact[k] = std::sqrt(tail / energy[last]);
  auto first_below = [&](const std::vector<double>& s, double th) {
    for (std::size_t k = 0; k < s.size(); ++k)
      if (std::isfinite(s[k]) && s[k] < th) return static_cast<int>(k);
    return -1;
  };
  std::printf("threshold  rel_res  energy_est(d=%d)  energy_exact  vn_err  box_err\n", delay);
  for (double th : {1e-1, 3e-2, 1e-2, 3e-3, 1e-3, 3e-4, 1e-4})
    std::printf("%9.0e  %7d  %16d  %12d  %6d  %7d\n", th, first_below(rel_res, th), first_below(est, th),
                first_below(exact, th), first_below(err_vn, th), first_below(err_box, th));
  std::printf("at rel_res 1e-3 (iteration %d): vn_err %.2e box_err %.2e energy_exact %.2e\n",
              first_below(rel_res, 1e-3), err_vn[first_below(rel_res, 1e-3)],
              err_box[first_below(rel_res, 1e-3)], exact[first_below(rel_res, 1e-3)]);
  if (std::getenv("CG_PROBE_TRACE"))
    for (int k = 0; k < last; k += 5)
      std::printf("it %d res %.3e est %.3e exact %.3e vn %.3e box %.3e\n", k, rel_res[k], est[k], exact[k],
                  err_vn[k], err_box[k]);
}
