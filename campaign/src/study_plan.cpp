// `sinter campaign plan`: the expansion of a study as a table, one row per run.
#include <algorithm>

#include "json_reader.hpp"
#include "sinter/campaign/study.hpp"

namespace sinter::campaign {

std::string format_plan_table(const Study& study) {
  std::vector<std::string> header{"#"};
  for (const auto& a : study.axis_names) header.push_back(a);
  header.push_back("run");
  header.push_back("packing");
  std::vector<std::vector<std::string>> rows;
  for (std::size_t i = 0; i < study.runs.size(); ++i) {
    const RunSpec& r = study.runs[i];
    std::vector<std::string> row{std::to_string(i + 1)};
    for (const auto& a : study.axis_names)
      row.push_back(r.axes.contains(a) ? detail::value_text(r.axes[a]) : "");
    row.push_back(short_id(r.id));
    row.push_back(short_id(r.packing.id));
    rows.push_back(std::move(row));
  }
  std::vector<std::size_t> width(header.size());
  for (std::size_t c = 0; c < header.size(); ++c) {
    width[c] = header[c].size();
    for (const auto& row : rows) width[c] = std::max(width[c], row[c].size());
  }
  auto line = [&](const std::vector<std::string>& cells) {
    std::string s;
    for (std::size_t c = 0; c < cells.size(); ++c) {
      if (c) s += "  ";
      s += cells[c];
      if (c + 1 < cells.size()) s += std::string(width[c] - cells[c].size(), ' ');
    }
    return s + "\n";
  };
  std::string out = line(header);
  for (const auto& row : rows) out += line(row);
  out += std::to_string(study.runs.size()) + " runs on " + std::to_string(study.packings.size()) +
         " packings (study " + study.name + ")\n";
  return out;
}

}  // namespace sinter::campaign
