#pragma once
// Figures from a campaign store with gnuplot (pngcairo): per study, density vs time and mean Z
// vs density, one line per run, coloured by the study's axes (replicate/seed axes share a
// colour) and titled by their values.
#include <string>
#include <vector>

namespace sinter::campaign {

struct PlotOptions {
  std::string db_path, out_dir = "results";
  std::string study;           // empty: every study in the db
  std::string gnuplot = "gnuplot";
};
// Returns the PNG files written (atomically). Throws naming the db or gnuplot's error.
std::vector<std::string> plot_campaign(const PlotOptions& o);

}  // namespace sinter::campaign
