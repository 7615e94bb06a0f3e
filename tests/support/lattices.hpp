#pragma once
// Test fixtures: perfect lattices and random packings.
#include <random>

#include "sinter/configuration.hpp"

namespace sinter::test {

// Simple cubic: n^3 spheres of radius R at spacing s R.
inline Configuration sc_lattice(int n, double R, double s) {
  Configuration c;
  const double d = s * R;
  c.box_m = n * d;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) {
        c.position_m.push_back(Vec3(i + 0.5, j + 0.5, k + 0.5) * d);
        c.radius_m.push_back(R);
      }
  return c;
}

// Simple cubic with every centre displaced uniformly in [-a, a]^3 R: tangential motion and
// rotations appear while Z stays 6.
inline Configuration jittered_sc_lattice(int n, double R, double s, double a, unsigned seed) {
  Configuration c = sc_lattice(n, R, s);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  for (auto& x : c.position_m) x += Vec3(u(rng), u(rng), u(rng)) * a * R;
  return c;
}

// Body-centred cubic: 2 n^3 spheres, nearest-neighbour distance s R.
inline Configuration bcc_lattice(int n, double R, double s) {
  Configuration c;
  const double a = 2 * s * R / std::sqrt(3.0);
  c.box_m = n * a;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k)
        for (int b = 0; b < 2; ++b) {
          c.position_m.push_back((Vec3(i + 0.25, j + 0.25, k + 0.25) + 0.5 * b * Vec3::Ones()) * a);
          c.radius_m.push_back(R);
        }
  return c;
}

// n log-normal radii (median R, SD sigma of ln r, clipped at +-3 sigma); adds their volume to vol.
inline std::vector<double> clipped_lognormal_radii(std::mt19937_64& rng, int n, double R, double sigma, double& vol) {
  std::normal_distribution<double> g(0, 1);
  std::vector<double> radii;
  for (int i = 0; i < n; ++i) {
    const double z = std::max(-3.0, std::min(3.0, g(rng)));
    radii.push_back(R * std::exp(sigma * z));
    vol += 4.0 / 3.0 * 3.14159265358979 * std::pow(radii.back(), 3);
  }
  return radii;
}

// Random spheres, overlaps allowed, log-normal radii, at density rho: a cheap stand-in for a
// packing in tests of contact counting (not a physical packing).
inline Configuration random_packing(int n, double R, double sigma, double rho, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  Configuration c;
  double vol = 0;
  c.radius_m = clipped_lognormal_radii(rng, n, R, sigma, vol);
  c.box_m = std::cbrt(vol / rho);
  for (int i = 0; i < n; ++i) c.position_m.push_back(Vec3(u(rng), u(rng), u(rng)) * c.box_m);
  return c;
}

// Aggregate-like packing: each new sphere is placed at a random direction from a random earlier
// one at a centre distance (r_i + r_j) * U(0.996, 1.006) and kept if it overlaps no other sphere
// by more than 0.4 %. All contacts are then in the trusted table range (s in ~[1.99, 2.016]).
inline Configuration contact_packing(int n, double R, double sigma, double rho, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> u(0, 1);
  Configuration c;
  double vol = 0;
  const std::vector<double> radii = clipped_lognormal_radii(rng, n, R, sigma, vol);
  c.box_m = std::cbrt(vol / rho);
  c.position_m.push_back(Vec3(u(rng), u(rng), u(rng)) * c.box_m);
  c.radius_m.push_back(radii[0]);
  for (int i = 1; i < n; ++i) {
    for (int attempt = 0; attempt < 100000; ++attempt) {
      const int j = static_cast<int>(u(rng) * c.size());
      Vec3 dir(g(rng), g(rng), g(rng));
      dir.normalize();
      Vec3 x = c.position_m[j] + dir * (radii[i] + c.radius_m[j]) * (0.996 + 0.01 * u(rng));
      for (int k = 0; k < 3; ++k) x[k] -= c.box_m * std::floor(x[k] / c.box_m);
      bool ok = true;
      for (std::size_t k = 0; k < c.size() && ok; ++k) {
        const double d = minimum_image(x - c.position_m[k], c.box_m).norm();
        ok = d > (radii[i] + c.radius_m[k]) * 0.996;
      }
      if (ok) {
        c.position_m.push_back(x);
        c.radius_m.push_back(radii[i]);
        break;
      }
    }
  }
  return c;
}

}  // namespace sinter::test
