#pragma once
// One function per reader, fed the raw bytes of an input: shared by the libFuzzer harnesses
// (fuzz_*.cpp) and by the regression test of what they found (tests/test_fuzz_regressions.cpp).
// Each may throw InputError (a clear error); anything else escaping is a finding.
#include <unistd.h>

#include <cstring>
#include <fstream>
#include <string>

#include "sinter/binary_io.hpp"
#include "sinter/campaign/study.hpp"
#include "sinter/campaign/worker.hpp"
#include "sinter/configuration.hpp"
#include "sinter/simulation.hpp"

namespace sinter::fuzz {

// The readers that take a path read this file (per process, in /dev/shm: no disk writes).
// `checksum`: append the SHA-256 trailer the binary readers verify, so that mutations reach
// the parser instead of all stopping at the checksum.
inline std::string write_input(const std::string& bytes, const char* ext, bool checksum = false) {
  const std::string path = "/dev/shm/sinter-fuzz-" + std::to_string(::getpid()) + ext;
  std::ofstream(path, std::ios::binary | std::ios::trunc) << (checksum ? bytes + sha256_bytes(bytes) : bytes);
  return path;
}

inline void study(const std::string& bytes) { campaign::load_study_text(bytes, "fuzz.json"); }

inline void params(const std::string& bytes) {
  const std::string path = write_input(bytes, ".json");
  const auto doc = campaign::parse_json_file(path);
  try {
    campaign::simulation_params_from_json(doc, path);
  } catch (const InputError&) {
  }
  campaign::packing_params_from_json(doc, path);
}

// .sinp when it starts with the magic (checksum appended), extended XYZ otherwise.
inline void configuration(const std::string& bytes) {
  const bool binary = bytes.size() >= 8 && std::memcmp(bytes.data(), "SINTERPK", 8) == 0;
  read_configuration(write_input(bytes, ".sinp", binary));
}

// Restored with the parameters the seed checkpoint was written with (fuzz/params.json): the
// fingerprint must match to reach the state.
inline void checkpoint(const std::string& bytes) {
  static const SimulationParams p = campaign::simulation_params_from_json(
      campaign::parse_json_file(SINTER_FUZZ_DIR "/params.json"), "params.json");
  Simulation::restore(write_input(bytes, ".ckpt", true), p);
}

inline void result(const std::string& bytes) { campaign::read_result(write_input(bytes, ".json")); }

}  // namespace sinter::fuzz
