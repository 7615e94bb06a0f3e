#pragma once
// A particle configuration (a packing): spheres in a periodic cube, plus free-form metadata.
#include <map>
#include <string>
#include <vector>

#include "sinter/types.hpp"

namespace sinter {

struct Configuration {
  double box_m = 0;                 // edge of the periodic cube
  std::vector<Vec3> position_m;     // centres, wrapped into [0, box)
  std::vector<double> radius_m;
  std::vector<std::string> species; // optional (empty: all "A")
  std::map<std::string, std::string> meta;  // provenance: generator parameters, seed, statistics

  std::size_t size() const { return radius_m.size(); }
  double solid_volume_m3() const;
  double density() const;  // sum of sphere volumes over box volume
  // Throws InputError naming `where` if sizes disagree, radii/box are not positive or finite.
  void validate(const std::string& where) const;
};

// File formats (documented in docs/formats.md):
//  - binary ".sinp": magic, version, N, box, positions, radii, metadata, SHA-256 trailer;
//  - extended XYZ ".xyz": OVITO-readable, lengths in metres.
// `read_configuration` picks the format by content, and throws InputError naming the file.
void write_configuration_binary(const Configuration& c, const std::string& path);
void write_configuration_xyz(const Configuration& c, const std::string& path);
void write_configuration(const Configuration& c, const std::string& path);  // by extension
Configuration read_configuration(const std::string& path);
// The same on a file's bytes already read (so that what is parsed is what was hashed).
Configuration parse_configuration(const std::string& bytes, const std::string& where);

// Write `bytes` to `path` atomically (temporary file in the same directory, fsync, rename).
void write_file_atomic(const std::string& path, const std::string& bytes);

}  // namespace sinter
