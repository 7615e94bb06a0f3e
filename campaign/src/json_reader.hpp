#pragma once
// Strict reading of user JSON (internal to campaign/): every error names where (a file), the
// JSON Pointer (RFC 6901) of the offending value, what was expected and what was found.
#include <nlohmann/json.hpp>
#include <limits>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "sinter/types.hpp"

namespace sinter::campaign::detail {

using nlohmann::json;

// Appends one reference token, escaping '~' and '/' as RFC 6901 requires.
std::string pointer_append(const std::string& pointer, const std::string& token);
std::string pointer_append(const std::string& pointer, std::size_t index);
// "" (the document root) is shown as "(root)".
std::string pointer_display(const std::string& pointer);
// "the number 3", "the string \"abc\"", "an object", ...: for the "got ..." part of messages.
std::string describe(const json& v);
// Shortest round-trip decimal of a double (std::to_chars), e.g. 1 -> "1", 1e-3 -> "0.001".
std::string number_text(double x);
// A value as shown in tables and messages: strings unquoted, numbers by number_text.
std::string value_text(const json& v);

// Deepest nesting of arrays and objects accepted in any JSON we read (a study needs about 6).
inline constexpr int kMaxJsonDepth = 64;
// nlohmann's parser and valijson recurse once per level, so 100,000 nested arrays overflow the
// stack: refuse deeper nesting by a flat scan first. Throws InputError naming `where`, the line
// and column, and the limit.
void check_json_depth(const std::string& text, const std::string& where, int limit = kMaxJsonDepth);

// An InputError that keeps its parts, so that an error found in a copied value can be re-reported
// at the place the value came from. what() is "<where>: <pointer>: <detail>".
struct JsonError : InputError {
  std::string where, pointer, detail;  // detail: "expected ..., got ..."
  JsonError(std::string w, std::string p, std::string d);
};

[[noreturn]] void fail(const std::string& where, const std::string& pointer,
                       const std::string& expected, const std::string& got);
[[noreturn]] void fail(const std::string& where, const std::string& pointer,
                       const std::string& expected, const json& got);
[[noreturn]] inline void fail(const std::string& where, const std::string& pointer,
                              const std::string& expected, const char* got) {
  fail(where, pointer, expected, std::string(got));
}

// Allowed interval of a number; `text` is the expectation in words ("a number > 0").
struct Range {
  double lo, hi;
  bool lo_open, hi_open;
  const char* text;
  bool contains(double x) const;
};
inline constexpr double kInf = std::numeric_limits<double>::infinity();
inline constexpr Range kAny{-kInf, kInf, true, true, "a number"};
inline constexpr Range kPositive{0, kInf, true, true, "a number > 0"};
inline constexpr Range kNonNegative{0, kInf, false, true, "a number >= 0"};
inline constexpr Range kUnit{0, 1, true, true, "a number in (0, 1)"};

// Reads one JSON object key by key; finish() rejects every key nobody asked for.
class ObjectReader {
 public:
  ObjectReader(const json& j, std::string where, std::string pointer);
  bool has(const char* key) const { return j_.contains(key); }
  const json* raw(const char* key);  // marks the key as known; nullptr when absent
  std::string pointer(const char* key) const { return pointer_append(pointer_, key); }
  const std::string& where() const { return where_; }
  const std::string& pointer() const { return pointer_; }

  // Each reader leaves `out` unchanged when the key is absent and returns whether it was present.
  bool number(const char* key, double& out, const Range& r);
  // Integral numbers (1 and 1.0 alike) in [lo, hi].
  bool integer(const char* key, long& out, long lo, long hi);
  bool integer(const char* key, int& out, int lo, int hi);
  bool string(const char* key, std::string& out);
  template <class E>
  bool enumeration(const char* key, E& out, std::initializer_list<std::pair<const char*, E>> names);

  void finish() const;  // throws on the first unknown key, listing the known ones

 private:
  const json& j_;
  std::string where_, pointer_;
  std::set<std::string> known_;
  std::vector<std::string> order_;  // known keys in the order asked, for the message
};

// Keys of the study's "packing" section: PackingParams keys common to all setups.
std::vector<std::string> packing_common_keys();

// Enum <-> name tables shared by reader and writer.
template <class E>
const char* enum_name(E v, std::initializer_list<std::pair<const char*, E>> names) {
  for (const auto& [n, e] : names)
    if (e == v) return n;
  return "?";
}

template <class E>
bool ObjectReader::enumeration(const char* key, E& out,
                               std::initializer_list<std::pair<const char*, E>> names) {
  std::string s;
  const json* v = raw(key);
  if (!v) return false;
  std::string expected = "one of";
  for (const auto& [n, e] : names) expected += std::string(" \"") + n + "\"";
  if (!v->is_string()) fail(where_, pointer(key), expected, *v);
  for (const auto& [n, e] : names)
    if (v->get<std::string>() == n) {
      out = e;
      return true;
    }
  fail(where_, pointer(key), expected, *v);
}

}  // namespace sinter::campaign::detail
