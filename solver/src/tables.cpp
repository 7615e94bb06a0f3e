#include "sinter/tables.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>

#include "sinter/types.hpp"

namespace sinter {
namespace {

// Natural cubic spline slopes at the knots (tridiagonal system, solved densely: few knots).
std::vector<double> spline_slopes(const std::vector<double>& x, const std::vector<double>& y) {
  const int n = static_cast<int>(x.size());
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(n);
  // Unknowns: slopes m_k. Continuity of the second derivative at interior knots; natural ends.
  for (int k = 0; k < n; ++k) {
    if (k == 0) {
      const double h = x[1] - x[0];
      A(0, 0) = 2 / h; A(0, 1) = 1 / h; b(0) = 3 * (y[1] - y[0]) / (h * h);
    } else if (k == n - 1) {
      const double h = x[k] - x[k - 1];
      A(k, k - 1) = 1 / h; A(k, k) = 2 / h; b(k) = 3 * (y[k] - y[k - 1]) / (h * h);
    } else {
      const double hl = x[k] - x[k - 1], hr = x[k + 1] - x[k];
      A(k, k - 1) = 1 / hl; A(k, k) = 2 / hl + 2 / hr; A(k, k + 1) = 1 / hr;
      b(k) = 3 * (y[k] - y[k - 1]) / (hl * hl) + 3 * (y[k + 1] - y[k]) / (hr * hr);
    }
  }
  Eigen::VectorXd m = A.partialPivLu().solve(b);
  return {m.data(), m.data() + n};
}

// Value and slope of the cubic Hermite spline with knot slopes m at s.
std::pair<double, double> hermite_at(const std::vector<double>& x, const std::vector<double>& y,
                                     const std::vector<double>& m, double s) {
  std::size_t k = 0;
  while (k + 2 < x.size() && s > x[k + 1]) ++k;
  const double h = x[k + 1] - x[k], t = (s - x[k]) / h;
  const double t2 = t * t, t3 = t2 * t;
  const double v = (2 * t3 - 3 * t2 + 1) * y[k] + (t3 - 2 * t2 + t) * h * m[k] +
                   (-2 * t3 + 3 * t2) * y[k + 1] + (t3 - t2) * h * m[k + 1];
  const double d = ((6 * t2 - 6 * t) * y[k] + (3 * t2 - 4 * t + 1) * h * m[k] +
                    (-6 * t2 + 6 * t) * y[k + 1] + (3 * t2 - 2 * t) * h * m[k + 1]) / h;
  return {v, d};
}

// A number as the tables and messages write it (1.805, 60).
std::string number_text(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

}  // namespace

SurfaceBranch::SurfaceBranch(const std::vector<double>& s, const std::vector<double>& X,
                             const std::vector<double>& F, double grid_step) {
  if (s.size() < 3) throw InputError("equilibrium table: a branch needs at least 3 trusted rows");
  for (std::size_t k = 1; k < s.size(); ++k)
    if (!(s[k] > s[k - 1])) throw InputError("equilibrium table: s must increase within a branch");
  const auto mX = spline_slopes(s, X), mF = spline_slopes(s, F);
  lo_ = s.front();
  hi_ = s.back();
  n_ = std::max(2, static_cast<int>(std::ceil((hi_ - lo_) / grid_step)) + 1);
  h_ = (hi_ - lo_) / (n_ - 1);
  inv_h_ = 1 / h_;
  struct Node {
    double X, dX, F, dF;
  };
  std::vector<Node> node(n_);
  for (int k = 0; k < n_; ++k) {
    const double sk = (k == n_ - 1) ? hi_ : lo_ + k * h_;
    const auto [x, dx] = hermite_at(s, X, mX, sk);
    const auto [f, df] = hermite_at(s, F, mF, sk);
    node[k] = {x, dx, f, df};
  }
  // Cubic Hermite on each cell in powers of t: y0 + m0 t + (3 dy - 2 m0 - m1) t^2 + (m0 + m1 - 2 dy) t^3
  // with dy = y1 - y0 and slopes m scaled by h. Cell n_ - 1 is the constant value at hi (s = hi
  // exactly gives k = n_ - 1, t = 0).
  auto cubic = [this](double y0, double d0, double y1, double d1, double* c) {
    const double m0 = h_ * d0, m1 = h_ * d1, dy = y1 - y0;
    c[0] = y0, c[1] = m0, c[2] = 3 * dy - 2 * m0 - m1, c[3] = m0 + m1 - 2 * dy;
  };
  cell_.assign(n_, SurfaceCell{});
  for (int k = 0; k + 1 < n_; ++k) {
    cubic(node[k].X, node[k].dX, node[k + 1].X, node[k + 1].dX, cell_[k].X);
    cubic(node[k].F, node[k].dF, node[k + 1].F, node[k + 1].dF, cell_[k].F);
  }
  cell_[n_ - 1].X[0] = node.back().X;
  cell_[n_ - 1].F[0] = node.back().F;
  dX_lo_ = node.front().dX, dF_lo_ = node.front().dF, dX_hi_ = node.back().dX, dF_hi_ = node.back().dF;
}

BranchView SurfaceBranch::view() const {
  // Held below kHoldBelowS: there a straight line would take X (so eta ~ X^4) to zero or below
  // for large blend weights, and a sphere sinking into a bigger one would move at F_a / drag.
  BranchView v;
  v.lo = lo_, v.hi = hi_, v.inv_h = inv_h_, v.hold = std::min(kHoldBelowS, lo_);
  v.dX[0] = dX_lo_, v.dX[1] = dX_hi_, v.dF[0] = dF_lo_, v.dF[1] = dF_hi_;
  v.cell = cell_.data();
  return v;
}

BranchSwitchView SurfaceTable::switch_view(bool ramp) const {
  if (branches.size() < 2) return {};
  // Rows of both branches at one s (psi75 sc: 1.76) leave no interval to spread it over.
  if (ramp && switch_hi > switch_lo) return {switch_lo, 1 / (switch_hi - switch_lo), 0};
  return {s_jump(), 1e300, 1};  // |s - s_jump| <= ~10, so no overflow
}

SurfacePoint SurfaceTable::at(double s, bool ramp) const {
  const BranchView v[2] = {branches[0].view(), branches.size() > 1 ? branches[1].view() : branches[0].view()};
  const auto r = read_lattice(v, switch_view(ramp), s, 0.0);
  return {r.X, r.F, r.out_of_range};
}

SurfaceViews::SurfaceViews(const SurfaceTable& sc_table, const SurfaceTable& bcc_table, bool ramp) {
  auto flat = [ramp](const SurfaceTable& t, BranchView (&v)[2], BranchSwitchView& sw) {
    v[0] = t.branches[0].view();
    v[1] = t.branches.size() > 1 ? t.branches[1].view() : v[0];
    sw = t.switch_view(ramp);
  };
  flat(sc_table, sc, sc_switch);
  flat(bcc_table, bcc, bcc_switch);
}

EquilibriumSurfaces load_equilibrium_surfaces(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open equilibrium-surface table");
  std::string line;
  if (!std::getline(in, line)) throw InputError(path + ": empty file");
  std::map<std::string, int> col;
  {
    std::stringstream ss(line);
    std::string name;
    for (int k = 0; std::getline(ss, name, ','); ++k) col[name] = k;
  }
  for (const char* need : {"lattice", "Z", "psi_deg", "s", "branch", "X", "Fhat", "trusted"})
    if (!col.count(need)) throw InputError(path + ": header lacks column '" + need + "'");
  struct Rows {
    std::vector<double> s, X, F;
  };
  std::map<std::string, Rows> rows;  // key: lattice/branch
  double psi = -1;
  std::map<std::string, std::pair<double, double>> all_s;  // s range of every row, trusted or not
  for (const char* k : {"sc/closed_pores", "sc/open_pores", "bcc/closed_pores", "bcc/open_pores"})
    all_s[k] = {1e9, -1e9};
  // Every row's energy per grain where the table has the column (blank: none): where both branches
  // have rows at one s, the lower energy says which state is the equilibrium there.
  std::map<std::string, std::map<double, double>> energy;  // key -> s -> energy_grain (NaN: blank)
  const bool has_energy = col.count("energy_grain") != 0;
  for (int lineno = 2; std::getline(in, line); ++lineno) {
    if (line.empty()) continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) f.push_back(cell);
    if (line.back() == ',') f.push_back("");
    auto get = [&](const char* name) -> const std::string& {
      const int k = col[name];
      if (k >= static_cast<int>(f.size()))
        throw InputError(path + ":" + std::to_string(lineno) + ": missing column " + name);
      return f[k];
    };
    auto num = [&](const char* name) {
      try {
        std::size_t used = 0;
        const double v = std::stod(get(name), &used);
        if (used != get(name).size() || !std::isfinite(v)) throw std::invalid_argument(name);
        return v;
      } catch (const std::logic_error&) {
        throw InputError(path + ":" + std::to_string(lineno) + ": column " + name +
                         " is not a number: '" + get(name) + "'");
      }
    };
    const std::string key = get("lattice") + "/" + get("branch");
    auto& range = all_s[key];
    range.first = std::min(range.first, num("s"));
    range.second = std::max(range.second, num("s"));
    const bool energy_given = has_energy && col["energy_grain"] < static_cast<int>(f.size()) && !get("energy_grain").empty();
    energy[key][num("s")] = energy_given ? num("energy_grain") : std::nan("");
    if (num("trusted") != 1) continue;
    psi = num("psi_deg");
    Rows& r = rows[get("lattice") + "/" + get("branch")];
    r.s.push_back(num("s"));
    r.X.push_back(num("X"));
    r.F.push_back(num("Fhat"));
  }
  auto branch = [&](const std::string& key) {
    auto it = rows.find(key);
    if (it == rows.end()) throw InputError(path + ": no trusted rows for " + key);
    return SurfaceBranch(it->second.s, it->second.X, it->second.F);
  };
  // A lattice may lack a trusted closed-pore branch (psi45 sc: no converged closed-pore state
  // while the force is attractive, solver/data/psi45-README.md); it is then its open branch alone.
  auto lattice = [&](const std::string& name, int z, SurfaceTable& t) {
    t.z = z;
    if (rows.count(name + "/closed_pores")) {
      t.branches.push_back(branch(name + "/closed_pores"));
      t.branches.push_back(branch(name + "/open_pores"));
      // The branch switch lies between the last s where the closed-pore state is the equilibrium
      // and the first where the open-pore state is, rows trusted or not (psi60 sc: 1.71 and 1.72,
      // so s_jump = 1.715 as its README states): the table's rows say which branch is the
      // equilibrium at each s, and nothing in between. Where the branches' rows overlap (a
      // metastable state past the switch, computed so that each branch is data across the ramp),
      // the lower energy per grain says which state is the equilibrium at each common s.
      const std::string closed = name + "/closed_pores", open = name + "/open_pores";
      t.switch_lo = all_s[closed].second;
      t.switch_hi = all_s[open].first;
      const bool overlap = t.switch_lo > t.switch_hi;
      if (overlap) {
        double lo = -1e9, hi = 1e9;
        for (const auto& [s, e] : energy[closed]) {
          const auto other = energy[open].find(s);
          if (other != energy[open].end() && !(std::isfinite(e) && std::isfinite(other->second)))
            throw InputError(path + ": " + name + " branches overlap at s = " + number_text(s) +
                             " without energy_grain on both rows to say which is the equilibrium");
          if (other == energy[open].end() || e < other->second) lo = std::max(lo, s);
        }
        for (const auto& [s, e] : energy[open]) {
          const auto other = energy[closed].find(s);
          if (other == energy[closed].end() || e < other->second) hi = std::min(hi, s);
        }
        t.switch_lo = lo, t.switch_hi = hi;
        if (!(lo < hi))
          throw InputError(path + ": " + name + " branches overlap in s and their energies do not cross once (closed-pore "
                           "equilibrium up to s = " + number_text(lo) + ", open-pore from s = " + number_text(hi) + ")");
      }
      // Without overlap, no trusted row lies across the switch; with it, each branch's trusted rows
      // must reach the switch from its own side.
      const bool ordered = overlap ? t.branches[0].lo() < t.s_jump() && t.s_jump() < t.branches[1].hi()
                                   : t.s_jump() > t.branches[0].hi() - 1e-12 && t.s_jump() < t.branches[1].lo();
      if (!(t.switch_lo <= t.switch_hi && ordered)) throw InputError(path + ": " + name + " branches overlap in s");
    } else {
      t.branches.push_back(branch(name + "/open_pores"));
    }
  };
  EquilibriumSurfaces out;
  out.source = path;
  out.psi_deg = psi;
  lattice("sc", 6, out.sc);
  lattice("bcc", 8, out.bcc);
  return out;
}

namespace {

std::string data_dir() {
  const char* env = std::getenv("SINTER_DATA_DIR");
  return env ? env : SINTER_DATA_DIR;
}

}  // namespace

std::vector<double> shipped_dihedral_angles() {
  std::vector<double> out;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(data_dir(), ec)) {
    const std::string name = e.path().filename().string();
    if (name.size() < 8 || name.rfind("psi", 0) != 0 || e.path().extension() != ".csv") continue;
    const std::string num = name.substr(3, name.size() - 7);
    try {
      std::size_t used = 0;
      const double v = std::stod(num, &used);
      if (used == num.size() && number_text(v) == num) out.push_back(v);
    } catch (const std::logic_error&) {
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::string shipped_table_path(double psi_deg) {
  const auto angles = shipped_dihedral_angles();
  if (std::find(angles.begin(), angles.end(), psi_deg) == angles.end()) {
    std::string list;
    for (double a : angles) list += (list.empty() ? "" : ", ") + number_text(a);
    throw InputError("material.dihedral_psi_deg = " + number_text(psi_deg) +
                     ": no equilibrium-surface table ships for this half dihedral angle (shipped: " +
                     (list.empty() ? "none" : list) + " degrees, in " + data_dir() +
                     "). Values between shipped angles are refused, not interpolated (the error of "
                     "interpolating is not measured); make a table with tools/surfaces/surfaces.py "
                     "(docs/surfaces.md) and pass it as model.table_path.");
  }
  return data_dir() + "/psi" + number_text(psi_deg) + ".csv";
}

const EquilibriumSurfaces& shipped_equilibrium_surfaces(double psi_deg) {
  static std::mutex m;
  static std::map<double, std::unique_ptr<EquilibriumSurfaces>> cached;
  std::lock_guard<std::mutex> lock(m);
  auto& slot = cached[psi_deg];
  if (!slot) {
    const std::string path = shipped_table_path(psi_deg);
    auto t = std::make_unique<EquilibriumSurfaces>(load_equilibrium_surfaces(path));
    if (t->psi_deg != psi_deg)
      throw InputError(path + ": psi_deg column says " + number_text(t->psi_deg) + ", file name says " +
                       number_text(psi_deg));
    slot = std::move(t);
  }
  return *slot;
}

}  // namespace sinter
