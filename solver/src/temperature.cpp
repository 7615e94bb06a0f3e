#include "sinter/temperature.hpp"

#include <cmath>
#include <limits>
#include <string>

#include "sinter/types.hpp"

namespace sinter {

TemperatureProgram::TemperatureProgram(const TemperatureProgramSpec& spec) {
  const double inf = std::numeric_limits<double>::infinity();
  if (!(spec.start_K > 0)) throw InputError("temperature: start temperature must be positive");
  double t = 0, T = spec.start_K;
  for (std::size_t k = 0; k < spec.segments.size(); ++k) {
    const TemperatureSegment& s = spec.segments[k];
    const std::string where = "temperature: segment " + std::to_string(k) + ": ";
    if (s.kind == TemperatureSegment::ramp) {
      if (!(s.rate_K_s != 0) || !std::isfinite(s.rate_K_s)) throw InputError(where + "ramp rate must be non-zero");
      if (!(s.target_K > 0)) throw InputError(where + "ramp target must be positive");
      const double dt = (s.target_K - T) / s.rate_K_s;
      if (!(dt >= 0)) throw InputError(where + "ramp rate has the wrong sign for its target");
      pieces_.push_back({t, t + dt, T, s.rate_K_s});
      t += dt;
      T = s.target_K;
    } else {
      const bool last = k + 1 == spec.segments.size();
      const double dt = s.duration_s > 0 ? s.duration_s : (last ? inf : -1);
      if (dt < 0) throw InputError(where + "only the last hold may be unbounded");
      pieces_.push_back({t, t + dt, T, 0});
      t += dt;
    }
  }
  if (pieces_.empty() || std::isfinite(t)) pieces_.push_back({t, inf, T, 0});  // hold forever
}

double TemperatureProgram::at(double t_s) const {
  for (const Piece& p : pieces_)
    if (t_s < p.t1) return p.T0 + p.rate * (std::max(t_s, p.t0) - p.t0);
  const Piece& p = pieces_.back();
  return p.T0 + p.rate * (p.t1 - p.t0);
}

double TemperatureProgram::rate_at(double t_s) const {
  for (const Piece& p : pieces_)
    if (t_s < p.t1) return p.rate;
  return 0;
}

double TemperatureProgram::next_breakpoint(double t_s) const {
  for (const Piece& p : pieces_)
    if (t_s < p.t1) return p.t1;
  return std::numeric_limits<double>::infinity();
}

}  // namespace sinter
