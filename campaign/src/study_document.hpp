#pragma once
// Reading a study document (internal): strict JSON parsing and JSON Schema validation.
#include <nlohmann/json.hpp>
#include <string>

namespace sinter::campaign::detail {

// Parses JSON keeping key order; malformed text and duplicate keys throw InputError naming
// `where`, with line and column (malformed) or the JSON Pointer (duplicate).
nlohmann::ordered_json parse_json_text(const std::string& text, const std::string& where);

// Directory of the shipped schemas: $SINTER_SCHEMA_DIR, else <source>/studies/schema.
std::string schema_dir();
// Validates `doc` against <schema_dir>/<schema_file> (JSON Schema draft 7, valijson); throws
// JsonError at the most specific failing location.
void validate_against_schema(const nlohmann::json& doc, const std::string& schema_file,
                             const std::string& where);

}  // namespace sinter::campaign::detail
