#include "sinter/sample_csv.hpp"

#include <cstdio>

namespace sinter {

void write_samples_csv_header(std::ostream& out) {
  out << "step,t_s,temperature_K,density,mean_z,box_m,strain_rate_1_s,neck_ratio_mean,"
         "neck_ratio_sd,contacts,contacts_formed,contacts_lost,solver_iterations,"
         "solver_residual,out_of_range_fraction,background_drag_N_s_m,wall_s";
  for (int k = 0; k < kZHistogramBins; ++k) out << ",z" << k << (k + 1 == kZHistogramBins ? "plus" : "");
  out << '\n';
}

void write_sample_csv_row(std::ostream& out, const Sample& s) {
  char buf[512];
  std::snprintf(buf, sizeof buf, "%ld,%.10g,%.8g,%.10g,%.8g,%.10g,%.8g,%.8g,%.8g,%ld,%ld,%ld,%d,%.4g,%.6g,%.4g,%.4g",
                s.step, s.t_s, s.temperature_K, s.density, s.mean_z, s.box_m, s.strain_rate_1_s,
                s.neck_ratio_mean, s.neck_ratio_sd, s.contacts, s.contacts_formed, s.contacts_lost,
                s.solver_iterations, s.solver_residual, s.out_of_range_fraction, s.background_drag_N_s_m, s.wall_s);
  out << buf;
  for (int v : s.z_histogram) out << ',' << v;
  out << '\n';
}

}  // namespace sinter
