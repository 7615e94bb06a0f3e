#pragma once
// The shipped psi60 table with three made-up bcc closed-pore rows below its first bcc row (1.79):
// the loader then gives bcc two branches switched at bcc_jump = (1.785 + 1.79) / 2 = 1.7875, as
// it does sc. The rows' values are arbitrary (not surfaces); tests read them back.
#include <fstream>
#include <sstream>
#include <string>

#include "sinter/tables.hpp"
#include "support/temp_dir.hpp"

namespace sinter::test {

struct BccClosedRow {
  double s, X, F;
};
inline constexpr BccClosedRow kBccClosedRows[] = {{1.765, 0.62, 11.5}, {1.775, 0.59, 11.2}, {1.785, 0.57, 10.2}};
inline constexpr double kBccClosedJump = 1.7875;

inline std::string table_with_bcc_closed_rows(const TempDir& dir) {
  std::ifstream in(shipped_table_path(60));
  std::stringstream text;
  text << in.rdbuf();
  for (const auto& r : kBccClosedRows)
    text << "bcc,8,60.0," << r.s << ",closed_pores," << r.X << "," << r.F << ",,,,1,,\n";
  const std::string path = dir.file("psi60-bcc-closed.csv");
  std::ofstream(path) << text.str();
  return path;
}

}  // namespace sinter::test
