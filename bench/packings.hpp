#pragma once
// Benchmark fixtures: synthetic packings with a chosen mean Z, their contacts and a quasi-static
// system assembled on them. Header-only so that every bench_*.cpp can include it.
//
// The synthetic packing is an fcc lattice of (nearly) equal spheres, every site jittered by a
// Gaussian, with the radius scale chosen so that exactly round(Z N / 2) lattice-neighbour pairs
// satisfy r_ij < eta (r_i + r_j): Z = 6 puts the contact criterion at the median neighbour
// distance, Z = 10 at its 83 % quantile. Overlaps stay within the trusted table range (s >= 1.9).
// Only fcc nearest neighbours can touch (second neighbours sit 41 % further out).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <numeric>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "sinter/cell_list.hpp"
#include "sinter/configuration.hpp"
#include "sinter/contact_law.hpp"
#include "sinter/neighbor_list.hpp"
#include "sinter/packing_generator.hpp"
#include "sinter/params.hpp"
#include "sinter/quasi_static.hpp"
#include "sinter/tables.hpp"

namespace sinter::bench {

enum class Order { sorted, shuffled };  // cell order (as Simulation keeps it) or random order
enum class Kind { fcc, generated_mono, generated_lognormal };

struct FixtureSpec {
  Kind kind = Kind::fcc;
  int cells = 14;            // fcc cells per side: N = 4 cells^3 (14 -> 10976, 23 -> 48668)
  double target_z = 6;
  double jitter = 0.006;     // site jitter SD per coordinate, in units of the touching distance 2r
  double sigma_ln = 0;       // > 0: log-normal radii (SD of ln r) on the same lattice
  Order order = Order::sorted;
  std::uint64_t seed = 42;
  double radius_m = 75e-9;   // nominal radius
  double eta = 1.008;
};

inline int fcc_cells_for(long n) { return static_cast<int>(std::lround(std::cbrt(n / 4.0))); }

// Cell order of particles as Simulation::Impl::spatial_sort does it (stable within a cell).
inline void cell_sort(Configuration& c, double cutoff_m) {
  CellList cl;
  cl.build(c.position_m, c.box_m, std::min(0.5 * c.box_m, cutoff_m));
  const std::vector<int>& order = cl.cell_particles();
  Configuration o = c;
  for (std::size_t k = 0; k < order.size(); ++k) {
    o.position_m[k] = c.position_m[order[k]];
    o.radius_m[k] = c.radius_m[order[k]];
  }
  c = std::move(o);
}

// Shuffled: a random permutation. Sorted: the same cell grid as Simulation::Impl::spatial_sort
// (cutoff eta 2 rmax + skin, skin 5 % of rmax), so that a Simulation built on this packing keeps
// the particle order (its first sort is the identity: the cell sort is a stable counting sort).
inline void reorder(Configuration& c, Order order, std::uint64_t seed, double eta = 1.008) {
  const long n = static_cast<long>(c.size());
  if (order == Order::shuffled) {
    std::mt19937_64 rng(seed ^ 0x5eedull);
    std::vector<int> perm(n);
    std::iota(perm.begin(), perm.end(), 0);
    std::shuffle(perm.begin(), perm.end(), rng);
    Configuration o = c;
    for (long i = 0; i < n; ++i) {
      o.position_m[i] = c.position_m[perm[i]];
      o.radius_m[i] = c.radius_m[perm[i]];
    }
    c = std::move(o);
  } else {
    const double rm = *std::max_element(c.radius_m.begin(), c.radius_m.end());
    cell_sort(c, eta * 2 * rm + SimulationParams{}.neighbor_skin_fraction * rm);
  }
}

inline Configuration fcc_packing(const FixtureSpec& f) {
  std::mt19937_64 rng(f.seed);
  std::normal_distribution<double> gauss(0, 1);
  const int m = f.cells;
  const double d0 = 2 * f.radius_m;          // nearest-neighbour distance before scaling
  const double a = d0 * std::sqrt(2.0);      // lattice constant
  Configuration c;
  c.box_m = m * a;
  const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  for (int ix = 0; ix < m; ++ix)
    for (int iy = 0; iy < m; ++iy)
      for (int iz = 0; iz < m; ++iz)
        for (const auto& b : basis) {
          Vec3 p((ix + b[0]) * a, (iy + b[1]) * a, (iz + b[2]) * a);
          for (int k = 0; k < 3; ++k) {
            p[k] += f.jitter * d0 * gauss(rng);
            p[k] -= c.box_m * std::floor(p[k] / c.box_m);
          }
          c.position_m.push_back(p);
          c.radius_m.push_back(f.sigma_ln > 0 ? f.radius_m * std::exp(f.sigma_ln * gauss(rng)) : f.radius_m);
        }
  const long n = static_cast<long>(c.size());
  // Ratios r_ij / (r_i + r_j) of all near pairs; the radius scale puts eta at the k-th smallest.
  const double rmax = *std::max_element(c.radius_m.begin(), c.radius_m.end());
  const double cut = std::max(1.2 * d0, 2.4 * rmax);
  if (cut >= 0.5 * c.box_m) throw std::invalid_argument("fcc_packing: box too small");
  CellList cl;
  cl.build(c.position_m, c.box_m, cut);
  std::vector<double> ratio;
  cl.for_each_pair(c.position_m, [&](int i, int j, const Vec3& d) {
    ratio.push_back(d.norm() / (c.radius_m[i] + c.radius_m[j]));
  });
  const long k = std::lround(f.target_z * n / 2);
  if (k < 1 || k >= static_cast<long>(ratio.size()))
    throw std::invalid_argument("fcc_packing: target Z out of reach");
  std::nth_element(ratio.begin(), ratio.begin() + k, ratio.end());
  const double above = ratio[k];
  const double below = *std::max_element(ratio.begin(), ratio.begin() + k);
  const double scale = 0.5 * (below + above) / f.eta;
  for (double& r : c.radius_m) r *= scale;

  reorder(c, f.order, f.seed);
  c.meta["fixture"] = "fcc_jitter";
  return c;
}

// A packing of the project's generator (MODEL.md section 8) with N = 4 cells^3 particles at the
// generator's default density, read from $SINTER_BENCH_PACKINGS (default ./packings) or made and
// saved there on first use (about a minute per 10k particles).
inline Configuration generated_packing(const FixtureSpec& f) {
  const char* env = std::getenv("SINTER_BENCH_PACKINGS");
  const std::filesystem::path dir = env ? env : "packings";
  const long n = 4L * f.cells * f.cells * f.cells;
  const bool ln = f.kind == Kind::generated_lognormal;
  const std::filesystem::path path =
      dir / ("gen_" + std::to_string(n) + "_z" + std::to_string(static_cast<int>(f.target_z * 100)) +
             (ln ? "_lognormal" : "_mono") + ".sinp");
  Configuration c;
  if (std::filesystem::exists(path)) {
    c = read_configuration(path.string());
  } else {
    std::cerr << "generating " << path << " (cached for later runs)\n";
    PackingParams p;
    p.n_particles = n;
    p.target_z = f.target_z;
    p.distribution = ln ? SizeDistribution::lognormal : SizeDistribution::mono;
    p.median_radius_m = f.radius_m;
    p.contact_eta = f.eta;
    c = generate_packing(p);
    std::filesystem::create_directories(dir);
    write_configuration(c, path.string());
  }
  reorder(c, f.order, f.seed, f.eta);
  return c;
}

// Contacts in Verlet-list order (as Simulation finds them), and per-particle Z.
struct Contacts {
  std::vector<ContactGeometry> list;
  std::vector<int> z;
  double mean_z = 0;
};

inline Contacts find_contacts(const Configuration& c, double eta, int threads = 1) {
  NeighborList nl;
  const double rmax = *std::max_element(c.radius_m.begin(), c.radius_m.end());
  nl.build(c.position_m, c.radius_m, c.box_m, eta, 0.05 * rmax, threads);
  Contacts out;
  nl.find_contacts(c.position_m, c.radius_m, c.box_m, out.list, threads);
  out.z.assign(c.size(), 0);
  for (const auto& g : out.list) ++out.z[g.i], ++out.z[g.j];
  out.mean_z = 2.0 * out.list.size() / c.size();
  return out;
}

// Law at the default material and the default program's start temperature.
inline ContactLaw default_law(double mean_z, double temperature_K = 1150 + 273.15) {
  const SimulationParams p;
  return ContactLaw::at(p.material, p.model, shipped_equilibrium_surfaces(), temperature_K, mean_z);
}

// Everything a system benchmark needs, built once per (spec) and cached.
struct Fixture {
  Configuration config;
  Contacts contacts;
  ContactLaw law;
  double volume = 0;
};

inline Fixture make_fixture(const FixtureSpec& f) {
  Fixture fx;
  fx.config = f.kind == Kind::fcc ? fcc_packing(f) : generated_packing(f);
  fx.contacts = find_contacts(fx.config, f.eta);
  fx.law = default_law(fx.contacts.mean_z);
  fx.volume = std::pow(fx.config.box_m, 3);
  return fx;
}

inline void assemble(QuasiStaticSystem& sys, const Fixture& fx, Preconditioner pc, int threads) {
  const SimulationParams p;
  sys.assemble(fx.contacts.list, fx.config.radius_m, fx.contacts.z, fx.law, fx.volume,
               p.applied_pressure_Pa, p.quasi_static.background_drag, pc, threads);
}

}  // namespace sinter::bench
