#pragma once
// Studies: a JSON file validated against studies/schema/study.schema.json and expanded into runs.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sinter/packing_generator.hpp"
#include "sinter/params.hpp"

namespace sinter::campaign {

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

// JSON <-> solver structs. Unknown keys and wrong types throw InputError naming `where` + path.
SimulationParams simulation_params_from_json(const nlohmann::json& j, const std::string& where);
nlohmann::json to_json(const SimulationParams& p);
PackingParams packing_params_from_json(const nlohmann::json& j, const std::string& where);
nlohmann::json to_json(const PackingParams& p);

// Identity: canonical JSON (sorted keys, no whitespace, numbers by the stated policy) and SHA-256.
std::string canonical_json(const nlohmann::json& j);
std::string sha256_hex(const std::string& bytes);

}  // namespace sinter::campaign
