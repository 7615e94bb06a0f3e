#pragma once
// The shipped psi60 table with its bcc closed-pore rows (and its metastable open-pore rows below
// 1.81) replaced by three made-up closed-pore ones below its open-pore row at 1.81: bcc's two
// branches then switch at (1.785 + 1.81) / 2 = 1.7975. The rows' values are arbitrary (not
// surfaces); tests read them back.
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
inline constexpr double kBccClosedJump = 1.7975;

inline std::string table_with_bcc_closed_rows(const TempDir& dir) {
  std::ifstream in(shipped_table_path(60));
  std::stringstream text;
  // bcc rows go but the open-pore ones from 1.81 (the table's metastable open rows below go too).
  for (std::string line; std::getline(in, line);)
    if (line.rfind("bcc,8,60.0,", 0) != 0 ||
        (line.find(",open_pores,") != std::string::npos && std::stod(line.substr(11)) >= 1.8099))
      text << line << "\n";
  for (const auto& r : kBccClosedRows)
    text << "bcc,8,60.0," << r.s << ",closed_pores," << r.X << "," << r.F << ",,,,1,,\n";
  const std::string path = dir.file("psi60-bcc-closed.csv");
  std::ofstream(path) << text.str();
  return path;
}

}  // namespace sinter::test
