#pragma once
// Studies: a JSON file validated against studies/schema/study.schema.json and expanded into runs.
// The layout of study and params JSON: studies/schema/{study,params}.schema.json.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sinter/binary_io.hpp"
#include "sinter/configuration.hpp"
#include "sinter/packing_generator.hpp"
#include "sinter/params.hpp"

namespace sinter::campaign {

using sinter::kPackingGeneratorVersion;  // sinter/packing_generator.hpp


// Stage 1: a packing, identified by its own resolved generator parameters (seed included), so
// that every run on the same sample (both model variants, say) shares one packing.
struct PackingSpec {
  std::string id;          // SHA-256 hex of canonical(params) + generator version
  nlohmann::json params;   // resolved PackingParams as JSON
};

// Stage 2: a sintering run.
struct RunSpec {
  std::string id;          // SHA-256 hex of canonical(resolved params) + model version
  std::string study;       // study name
  nlohmann::json axes;     // axis name -> value, for the `runs` view
  nlohmann::json params;   // resolved SimulationParams as JSON (canonical form)
  PackingSpec packing;
  long ordinal = 0;        // position in the full expansion (kept when a shard takes a subset)
};

struct Study {
  std::string name, path, file_sha256;
  nlohmann::json document;
  std::vector<std::string> axis_names;
  std::vector<RunSpec> runs;
  std::vector<PackingSpec> packings;  // distinct, in first-use order
};

// Validates (schema and semantics) and expands; throws InputError naming file, JSON path and
// the expectation. Reads nothing else and writes nothing.
Study load_study(const std::string& path);
// The same on a document already in memory; `where` names it in messages.
Study load_study_text(const std::string& text, const std::string& where);

// Reads a JSON file strictly (duplicate keys refused); errors name the file and the line and
// column (malformed) or JSON Pointer (duplicate key). For --params files and the like.
nlohmann::json parse_json_file(const std::string& path);

// A setup read from a packing file (extended XYZ or .sinp) instead of generated: the study
// names the file and the SHA-256 of its bytes when it was planned. Reads the file once, checks
// the digest and parses those same bytes; throws InputError naming the file when it is missing,
// unreadable, not a packing, or changed since (digest differs).
Configuration read_planned_packing(const std::string& path, const std::string& sha256);

// One row per run: index, a column per axis, the short run id and short packing id.
std::string format_plan_table(const Study& study);
// Ids as shown to people: the first 12 hex digits.
inline std::string short_id(const std::string& id) { return id.substr(0, 12); }

// JSON <-> solver structs. Unknown keys and wrong types throw InputError naming `where` + path.
// to_json emits every key (the resolved form) but those written only when not the default (so
// that older run ids stay); temperatures in C and ramps in K/min as given. Variant constant_z8
// resolves to contact_z "fixed" with z_fixed 8 (what runs). every_parameter_key: a parameters
// object with those optional keys too (placeholder values), for checking a parameter path.
SimulationParams simulation_params_from_json(const nlohmann::json& j, const std::string& where);
nlohmann::json to_json(const SimulationParams& p);
nlohmann::json every_parameter_key();
PackingParams packing_params_from_json(const nlohmann::json& j, const std::string& where);
nlohmann::json to_json(const PackingParams& p);

// Identity: canonical JSON (sorted keys, no whitespace, every number a double in shortest
// round-trip form, so 1 and 1.0 are one value) and SHA-256. "threads" is left out of both ids:
// it is an execution setting, and changing the core count must not rerun a campaign.
std::string canonical_json(const nlohmann::json& j);
using sinter::sha256_hex;  // sinter/binary_io.hpp
std::string packing_identity(const nlohmann::json& packing_params,
                             const std::string& generator_version = kPackingGeneratorVersion);
// A packing read from a file: its identity is its content, not where it lies.
std::string file_packing_identity(const std::string& file_sha256);
// tables_sha256: SHA-256 of the equilibrium-surface table file the run reads.
std::string run_identity(const nlohmann::json& run_params, const std::string& packing_id,
                         const std::string& tables_sha256,
                         const std::string& model_version = SINTER_MODEL_VERSION);
// Packing seed of (setup, z0, replicate) from the study's base seed: a hash, below 2^53.
std::uint64_t derive_seed(std::uint64_t base_seed, const std::string& setup, double z0,
                          long replicate);

}  // namespace sinter::campaign
