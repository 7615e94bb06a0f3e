#pragma once
// Temperature program: start temperature, then ramps and holds (MODEL.md section 5).
#include "sinter/params.hpp"

namespace sinter {

class TemperatureProgram {
 public:
  explicit TemperatureProgram(const TemperatureProgramSpec& spec);  // throws InputError if invalid
  double at(double t_s) const;            // temperature in K
  double rate_at(double t_s) const;       // dT/dt in K/s (right-sided)
  double next_breakpoint(double t_s) const;  // start of the next segment after t (inf if none)

 private:
  struct Piece {
    double t0, t1, T0, rate;
  };
  std::vector<Piece> pieces_;
};

}  // namespace sinter
