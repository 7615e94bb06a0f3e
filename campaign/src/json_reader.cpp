#include "json_reader.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>


namespace sinter::campaign::detail {

std::string pointer_append(const std::string& pointer, const std::string& token) {
  std::string out = pointer + "/";
  for (char c : token) {
    if (c == '~') out += "~0";
    else if (c == '/') out += "~1";
    else out += c;
  }
  return out;
}

std::string pointer_append(const std::string& pointer, std::size_t index) {
  return pointer + "/" + std::to_string(index);
}

std::string pointer_display(const std::string& pointer) {
  return pointer.empty() ? "(root)" : pointer;
}

std::string number_text(double x) {
  if (x == 0) x = 0;  // -0 prints as 0
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, r.ptr);
}

std::string value_text(const json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number()) return number_text(v.get<double>());
  return v.dump();
}

std::string describe(const json& v) {
  switch (v.type()) {
    case json::value_t::null: return "null";
    case json::value_t::boolean: return v.get<bool>() ? "true" : "false";
    case json::value_t::string: return "the string " + v.dump();
    case json::value_t::number_integer:
    case json::value_t::number_unsigned:
    case json::value_t::number_float: return "the number " + number_text(v.get<double>());
    case json::value_t::array: return "an array of " + std::to_string(v.size());
    case json::value_t::object: return "an object";
    default: return "an unreadable value";
  }
}

void check_json_depth(const std::string& text, const std::string& where, int limit) {
  int depth = 0;
  bool in_string = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') ++i;
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > limit) {
        const auto line_start = text.rfind('\n', i);
        const std::size_t line = 1 + std::count(text.begin(), text.begin() + long(i), '\n');
        const std::size_t column = line_start == std::string::npos ? i + 1 : i - line_start;
        throw InputError(where + ": JSON nested deeper than the limit of " + std::to_string(limit) +
                         " levels (at line " + std::to_string(line) + ", column " +
                         std::to_string(column) + ")");
      }
    } else if (c == ']' || c == '}') {
      --depth;  // unbalanced text is the parser's to report
    }
  }
}

JsonError::JsonError(std::string w, std::string p, std::string d)
    : InputError(w + ": " + pointer_display(p) + ": " + d),
      where(std::move(w)),
      pointer(std::move(p)),
      detail(std::move(d)) {}

void fail(const std::string& where, const std::string& pointer, const std::string& expected,
          const std::string& got) {
  throw JsonError(where, pointer, "expected " + expected + ", got " + got);
}

void fail(const std::string& where, const std::string& pointer, const std::string& expected,
          const json& got) {
  fail(where, pointer, expected, describe(got));
}

bool Range::contains(double x) const {
  if (!std::isfinite(x)) return false;
  bool above = lo_open ? x > lo : x >= lo;
  bool below = hi_open ? x < hi : x <= hi;
  return above && below;
}

ObjectReader::ObjectReader(const json& j, std::string where, std::string pointer)
    : j_(j), where_(std::move(where)), pointer_(std::move(pointer)) {
  if (!j_.is_object()) fail(where_, pointer_, "an object", j_);
}

const json* ObjectReader::raw(const char* key) {
  if (known_.insert(key).second) order_.push_back(key);
  auto it = j_.find(key);
  return it == j_.end() ? nullptr : &*it;
}

bool ObjectReader::number(const char* key, double& out, const Range& r) {
  const json* v = raw(key);
  if (!v) return false;
  if (!v->is_number() || !r.contains(v->get<double>())) fail(where_, pointer(key), r.text, *v);
  out = v->get<double>();
  return true;
}

bool ObjectReader::integer(const char* key, long& out, long lo, long hi) {
  const json* v = raw(key);
  if (!v) return false;
  std::string expected =
      "a whole number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  if (!v->is_number()) fail(where_, pointer(key), expected, *v);
  double x = v->get<double>();
  if (!std::isfinite(x) || x != std::floor(x) || x < double(lo) || x > double(hi))
    fail(where_, pointer(key), expected, *v);
  out = static_cast<long>(x);
  return true;
}

bool ObjectReader::integer(const char* key, int& out, int lo, int hi) {
  long x = out;
  bool present = integer(key, x, lo, hi);
  out = static_cast<int>(x);
  return present;
}

bool ObjectReader::string(const char* key, std::string& out) {
  const json* v = raw(key);
  if (!v) return false;
  if (!v->is_string()) fail(where_, pointer(key), "a string", *v);
  out = v->get<std::string>();
  return true;
}

void ObjectReader::finish() const {
  for (const auto& [k, v] : j_.items()) {
    if (known_.count(k)) continue;
    std::string expected = "one of the keys";
    for (std::size_t i = 0; i < order_.size(); ++i)
      expected += (i ? ", " : " ") + order_[i];
    fail(where_, pointer_append(pointer_, k), expected, "the unknown key \"" + k + "\"");
  }
}

}  // namespace sinter::campaign::detail
