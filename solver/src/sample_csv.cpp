#include "sinter/sample_csv.hpp"

#include <cstdio>

#include "sinter/sample_fields.hpp"

namespace sinter {

void write_samples_csv_header(std::ostream& out) {
  const char* sep = "";
  for_each_sample_field([&](const auto& field) {
    if constexpr (std::decay_t<decltype(field)>::is_histogram) {
      for (int k = 0; k < kZHistogramBins; ++k)
        out << (k ? "," : sep) << 'z' << k << (k + 1 == kZHistogramBins ? "plus" : "");
    } else {
      out << sep << field.name;
    }
    sep = ",";
  });
  out << '\n';
}

void write_sample_csv_row(std::ostream& out, const Sample& s) {
  char buf[64];
  const char* sep = "";
  for_each_sample_field([&](const auto& field) {
    const auto& v = s.*field.member;
    if constexpr (std::decay_t<decltype(field)>::is_histogram) {
      for (std::size_t k = 0; k < v.size(); ++k) {
        std::snprintf(buf, sizeof buf, field.csv_format, v[k]);
        out << (k ? "," : sep) << buf;
      }
    } else {
      std::snprintf(buf, sizeof buf, field.csv_format, v);
      out << sep << buf;
    }
    sep = ",";
  });
  out << '\n';
}

}  // namespace sinter
