// Run and packing identity. Policy (pinned by tests/golden/identity.json):
//  - canonical JSON: object keys sorted bytewise, no whitespace, strings as JSON escapes them;
//  - every number is a double printed in its shortest round-trip form (std::to_chars), so
//    1, 1.0 and 1e0 are one value; -0 is 0; integers beyond 2^53 are refused (not doubles);
//  - id = SHA-256 hex of the canonical JSON of {"model_version" | "generator_version",
//    "params" (resolved, execution-only keys removed), "packing" (run: the packing's id),
//    "tables" (run: SHA-256 of the equilibrium-surface table file's bytes)};
//  - a packing read from a file: SHA-256 of {"sha256": the file's digest, "source": "file"}.

#include <cmath>
#include <stdexcept>

#include "json_reader.hpp"
#include "sinter/campaign/study.hpp"

namespace sinter::campaign {

namespace {
void write_canonical(const nlohmann::json& j, std::string& out) {
  using vt = nlohmann::json::value_t;
  switch (j.type()) {
    case vt::object: {
      out += '{';
      bool first = true;
      for (const auto& [k, v] : j.items()) {  // nlohmann::json keeps keys sorted (std::map)
        if (!first) out += ',';
        first = false;
        out += nlohmann::json(k).dump();
        out += ':';
        write_canonical(v, out);
      }
      out += '}';
      break;
    }
    case vt::array: {
      out += '[';
      for (std::size_t i = 0; i < j.size(); ++i) {
        if (i) out += ',';
        write_canonical(j[i], out);
      }
      out += ']';
      break;
    }
    case vt::number_integer:
    case vt::number_unsigned: {
      // |n| <= 2^53: every such integer is exactly a double, so 3 and 3.0 stay one value.
      constexpr std::uint64_t kLimit = std::uint64_t(1) << 53;
      const bool exact = j.is_number_unsigned()
                             ? j.get<std::uint64_t>() <= kLimit
                             : j.get<std::int64_t>() >= -std::int64_t(kLimit) &&
                                   j.get<std::int64_t>() <= std::int64_t(kLimit);
      if (!exact)
        throw std::invalid_argument("canonical_json: integer " + j.dump() +
                                    " is beyond 2^53, not exactly a double");
      const double d = j.get<double>();
      out += detail::number_text(d);
      break;
    }
    case vt::number_float: {
      const double d = j.get<double>();
      if (!std::isfinite(d)) throw std::invalid_argument("canonical_json: non-finite number");
      out += detail::number_text(d);
      break;
    }
    default:  // string, boolean, null
      out += j.dump();
  }
}

// Keys that choose how a run executes, not what it computes: changing them must not rerun it.
nlohmann::json without_execution_keys(nlohmann::json params) {
  params.erase("threads");
  return params;
}
}  // namespace

std::string canonical_json(const nlohmann::json& j) {
  std::string out;
  write_canonical(j, out);
  return out;
}


std::string packing_identity(const nlohmann::json& packing_params,
                             const std::string& generator_version) {
  return sha256_hex(canonical_json({{"generator_version", generator_version},
                                    {"params", without_execution_keys(packing_params)}}));
}

std::string file_packing_identity(const std::string& file_sha256) {
  return sha256_hex(canonical_json({{"source", "file"}, {"sha256", file_sha256}}));
}

std::string run_identity(const nlohmann::json& run_params, const std::string& packing_id,
                         const std::string& tables_sha256, const std::string& model_version) {
  return sha256_hex(canonical_json({{"model_version", model_version},
                                    {"packing", packing_id},
                                    {"tables", tables_sha256},
                                    {"params", without_execution_keys(run_params)}}));
}

std::uint64_t derive_seed(std::uint64_t base_seed, const std::string& setup, double z0,
                          long replicate) {
  const std::string h = sha256_hex(canonical_json(
      {{"base_seed", base_seed}, {"setup", setup}, {"z0", z0}, {"replicate", replicate}}));
  // First 52 bits of the digest (13 hex digits): below 2^53, so exact under the number policy.
  return std::stoull(h.substr(0, 13), nullptr, 16);
}

}  // namespace sinter::campaign
