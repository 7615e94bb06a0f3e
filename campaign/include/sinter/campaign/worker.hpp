#pragma once
// The child side of the scheduler: `sinter campaign run-one` and `sinter campaign make-packing`.
// A child never touches the database. It works in its own directory:
//   <workdir>/runs/<id>/lock          flock held for the child's lifetime (one child per run)
//   <workdir>/runs/<id>/checkpoint    Simulation::save_checkpoint, every --checkpoint-s seconds
//   <workdir>/runs/<id>/progress.json latest sample (t, density, Z), for the engine's heartbeat
//   <workdir>/runs/<id>/result.json   samples + summary, written atomically at the end
//   <workdir>/runs/<id>/starts.log    one line per solver start ("fresh", "resume", ...)
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "sinter/simulation.hpp"

namespace sinter::campaign {

// Exit codes of a child (sysexits.h values).
inline constexpr int kExitInterrupted = 75;  // checkpointed on SIGTERM/SIGINT; resume later
inline constexpr int kExitBadInput = 65;     // bad parameters/packing: retrying cannot help
inline constexpr int kExitInternal = 70;     // an unexpected exception
inline constexpr int kExitResource = 74;     // out of disk, file size, memory or descriptors: retry later

struct RunOneOptions {
  std::string params_path, packing_path, dir;
  int threads = 1;
  double checkpoint_s = 30;
};
int run_one(const RunOneOptions& o);  // returns the exit code

struct MakePackingOptions {
  std::string params_path, out_path;
  int threads = 1;
};
int make_packing(const MakePackingOptions& o);

nlohmann::json to_json(const Sample& s);
Sample sample_from_json(const nlohmann::json& j);
nlohmann::json to_json(const Summary& s);
Summary summary_from_json(const nlohmann::json& j);
Failure failure_from_string(const std::string& s);

struct RunResult {
  std::vector<Sample> samples;
  Summary summary;
  std::optional<long> resumed_from_step;  // first restore of the attempt that finished
};
// Throws InputError naming the file when missing, truncated or malformed.
RunResult read_result(const std::string& path);

std::string read_text_file(const std::string& path);

// ResourceError, std::bad_alloc, or a std::system_error with a resource errno (ENOSPC, EFBIG,
// ENOMEM, EMFILE, ...): the same work can succeed once the resource is back.
bool is_resource_failure(const std::exception& e);

}  // namespace sinter::campaign
