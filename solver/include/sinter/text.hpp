#pragma once
// Quoting shared by the extended-XYZ writer, the plot scripts and the store's JSON paths.
#include <string>
#include <string_view>

namespace sinter {

// s between double quotes, '"' and '\' escaped with a backslash.
inline std::string backslash_quoted(std::string_view s) {
  std::string r = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') r += '\\';
    r += c;
  }
  return r + "\"";
}

}  // namespace sinter
