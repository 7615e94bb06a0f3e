#include "study_document.hpp"

#include <cstdlib>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <valijson/adapters/nlohmann_json_adapter.hpp>
#include <valijson/schema.hpp>
#include <valijson/schema_parser.hpp>
#include <valijson/validation_results.hpp>
#include <valijson/validator.hpp>
#include <vector>

#include "json_reader.hpp"
#include "sinter/binary_io.hpp"

namespace sinter::campaign::detail {

namespace {

// Where the parser is, as a JSON Pointer: the parser callback only tells events, so keep a stack.
struct Frame {
  bool array = false;
  std::size_t index = 0;
  std::string key;
  std::set<std::string> keys;
};

std::string stack_pointer(const std::vector<Frame>& stack) {
  std::string p;
  for (const auto& f : stack) p = f.array ? pointer_append(p, f.index) : pointer_append(p, f.key);
  return p;
}

nlohmann::json read_json_file(const std::string& path) {
  std::string text;
  try {
    text = read_file_bytes(path, kMaxJsonFileBytes, "schema file");
  } catch (const InputError& e) {
    throw InputError(std::string(e.what()) + " (the schema file; set SINTER_SCHEMA_DIR?)");
  }
  return nlohmann::json(parse_json_text(text, path));
}

// valijson's context is {"<root>", "[key]", "[0]", ...}.
std::string context_pointer(const std::vector<std::string>& context) {
  std::string p;
  for (const auto& c : context) {
    if (c.size() >= 2 && c.front() == '[' && c.back() == ']')
      p = pointer_append(p, c.substr(1, c.size() - 2));
  }
  return p;
}

const nlohmann::json* at_pointer(const nlohmann::json& doc, const std::string& pointer) {
  try {
    return &doc.at(nlohmann::json::json_pointer(pointer));
  } catch (const nlohmann::json::exception&) {
    return nullptr;
  }
}

struct LoadedSchema {
  valijson::Schema schema;
};

const valijson::Schema& cached_schema(const std::string& dir, const std::string& file) {
  static std::mutex mutex;
  static std::map<std::string, std::unique_ptr<LoadedSchema>> cache;
  std::lock_guard lock(mutex);
  auto& slot = cache[dir + "/" + file];
  if (!slot) {
    auto loaded = std::make_unique<LoadedSchema>();
    const nlohmann::json root = read_json_file(dir + "/" + file);
    // $ref to another schema file ("params.schema.json") is looked up beside this one.
    auto fetch = [&dir](const std::string& uri) -> const nlohmann::json* {
      const auto slash = uri.find_last_of('/');
      const std::string name = slash == std::string::npos ? uri : uri.substr(slash + 1);
      return new nlohmann::json(read_json_file(dir + "/" + name));
    };
    auto free_doc = [](const nlohmann::json* d) { delete d; };
    valijson::SchemaParser parser(valijson::SchemaParser::kDraft7);
    valijson::adapters::NlohmannJsonAdapter adapter(root);
    parser.populateSchema(adapter, loaded->schema, fetch, free_doc);
    slot = std::move(loaded);
  }
  return slot->schema;
}

}  // namespace

nlohmann::ordered_json parse_json_text(const std::string& text, const std::string& where) {
  check_json_depth(text, where);
  using ev = nlohmann::ordered_json::parse_event_t;
  std::vector<Frame> stack;
  auto element_done = [&] {
    if (!stack.empty() && stack.back().array) ++stack.back().index;
  };
  auto callback = [&](int, ev event, nlohmann::ordered_json& parsed) {
    switch (event) {
      case ev::object_start: stack.emplace_back(); break;
      case ev::array_start:
        stack.emplace_back();
        stack.back().array = true;
        break;
      case ev::key: {
        auto& f = stack.back();
        f.key = parsed.get<std::string>();
        if (!f.keys.insert(f.key).second)
          throw JsonError(where, stack_pointer(stack),
                          "expected each key once in an object, got \"" + f.key + "\" again");
        break;
      }
      case ev::object_end:
      case ev::array_end:
        stack.pop_back();
        element_done();
        break;
      case ev::value: element_done(); break;
    }
    return true;
  };
  try {
    return nlohmann::ordered_json::parse(text, callback);
  } catch (const nlohmann::json::exception& e) {
    // e.what() is "[json.exception.parse_error.101] parse error at line L, column C: ..." or,
    // for a number beyond double (found by fuzz_params), "[...out_of_range.406] number overflow
    // parsing '1.1E666'".
    std::string msg = e.what();
    const auto at = msg.find("] ");
    if (at != std::string::npos) msg = msg.substr(at + 2);
    throw InputError(where + ": malformed JSON: " + msg);
  }
}

std::string schema_dir() {
  const char* env = std::getenv("SINTER_SCHEMA_DIR");
  if (env && *env) return env;
  return std::string(SINTER_SOURCE_DIR) + "/studies/schema";
}

void validate_against_schema(const nlohmann::json& doc, const std::string& schema_file,
                             const std::string& where) {
  const valijson::Schema& schema = cached_schema(schema_dir(), schema_file);
  valijson::Validator validator(valijson::Validator::kStrongTypes);
  valijson::ValidationResults results;
  valijson::adapters::NlohmannJsonAdapter target(doc);
  if (validator.validate(schema, target, &results)) return;
  // Report the deepest location (the most specific complaint); first such error wins.
  valijson::ValidationResults::Error error, best;
  std::size_t best_depth = 0;
  bool have = false;
  while (results.popError(error)) {
    if (!have || error.context.size() > best_depth) {
      best = error;
      best_depth = error.context.size();
      have = true;
    }
  }
  std::string pointer = context_pointer(best.context);
  const nlohmann::json* value = at_pointer(doc, pointer);
  const std::string got = value ? describe(*value) : std::string("nothing");
  const std::string& d = best.description;
  // valijson's wording for the two commonest mistakes, turned into "expected ..., got ...".
  const std::string unknown = "'properties' or 'additionalProperties' constraints: '";
  const std::string required = "required property '";
  if (auto at = d.find(unknown); at != std::string::npos && d.size() >= at + unknown.size() + 2) {
    const std::string key = d.substr(at + unknown.size(), d.size() - at - unknown.size() - 2);
    throw JsonError(where, pointer_append(pointer, key),
                    "expected one of the keys " + schema_file + " allows here, got the unknown key \"" +
                        key + "\"");
  }
  if (auto at = d.find(required); at != std::string::npos && d.size() >= at + required.size() + 2) {
    const std::string key = d.substr(at + required.size(), d.size() - at - required.size() - 2);
    throw JsonError(where, pointer, "expected the required key \"" + key + "\", got " + got + " without it");
  }
  throw JsonError(where, pointer, "expected what " + schema_file + " allows (" + d + "), got " + got);
}

}  // namespace sinter::campaign::detail
