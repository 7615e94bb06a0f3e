#pragma once
// CSV of sampled observables: one header row, one row per sample (SI units, names as Sample).
#include <ostream>
#include <vector>

#include "sinter/simulation.hpp"

namespace sinter {
void write_samples_csv_header(std::ostream& out);
void write_sample_csv_row(std::ostream& out, const Sample& s);
}  // namespace sinter
