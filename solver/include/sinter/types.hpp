#pragma once
// Basic vocabulary of the solver: SI units throughout (metres, seconds, kelvin, newtons).
#include <Eigen/Core>
#include <Eigen/Geometry>  // cross products
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace sinter {

using Vec3 = Eigen::Vector3d;

inline constexpr double kBoltzmann = 1.380649e-23;  // J/K
inline constexpr double kGasConstant = 8.314462618;  // J/(mol K)
inline constexpr double kPi = 3.14159265358979323846;

// Thrown for bad user input (files, parameters): the message names where and what.
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Thrown when the machine ran out of something (disk space, the file size limit, memory, file
// descriptors): nothing is wrong with the input, and the same work succeeds once it is back.
struct ResourceError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Minimum image of a separation in a periodic cube of edge L.
inline Vec3 minimum_image(Vec3 d, double L) {
  for (int k = 0; k < 3; ++k) d[k] -= L * std::nearbyint(d[k] / L);
  return d;
}

}  // namespace sinter
