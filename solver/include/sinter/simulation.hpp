#pragma once
// One sintering run: state, scheme, stop criteria, samples, summary, checkpoints.
#include <array>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "sinter/configuration.hpp"
#include "sinter/params.hpp"
#include "sinter/quasi_static.hpp"

namespace sinter {

inline constexpr int kZHistogramBins = 16;  // Z = 0 .. 14, last bin "15 or more"

// One output sample (MODEL.md section 9).
struct Sample {
  long step = 0;
  double t_s = 0, temperature_K = 0, density = 0, mean_z = 0;
  double box_m = 0, strain_rate_1_s = 0;
  double neck_ratio_mean = 0, neck_ratio_sd = 0;  // c / R* over contacts
  long contacts = 0, contacts_formed = 0, contacts_lost = 0;  // formed/lost since last sample
  int solver_iterations = 0;       // CG iterations of the last step
  double solver_residual = 0;      // relative residual of the last step
  double inertia_ratio = 0;        // explicit scheme only
  double background_drag_N_s_m = 0;  // zeta of the last solve (MODEL.md section 7)
  double out_of_range_fraction = 0;  // cumulative fraction of law evaluations outside the tables
  double wall_s = 0;               // since the run started (restores add up)
  std::array<int, kZHistogramBins> z_histogram{};
};

// Failure classes a scheme reports instead of crashing.
enum class Failure { none, diverged, singular, non_finite, step_underflow, solver_stalled };
std::string to_string(Failure f);

struct Summary {
  std::array<double, 4> time_to_density_s{};  // 0.70, 0.75, 0.80, 0.85 (NaN: not reached)
  double final_density = 0, final_mean_z = 0, final_time_s = 0;
  long steps = 0;
  Failure failure = Failure::none;
  std::string failure_message;
  std::string stop_reason;          // "density", "time", "steps", "failure"
  double out_of_range_fraction = 0;
  long law_evaluations = 0;
  OutOfRangeClasses out_of_range_classes;  // the run's out-of-range evaluations by class
  long cg_iterations_total = 0;
  long neighbor_rebuilds = 0;
  long solves = 0;           // quasi-static linear solves (two per accepted Heun step, one per rejected)
  long rejected_steps = 0;   // error control: steps redone with a smaller dt
  long factorizations = 0;   // numeric factorisations of the Cholesky preconditioner
};
inline constexpr std::array<double, 4> kSummaryDensities{0.70, 0.75, 0.80, 0.85};

class Simulation {
 public:
  Simulation(const Configuration& packing, const SimulationParams& params);
  ~Simulation();
  Simulation(Simulation&&) noexcept;
  Simulation& operator=(Simulation&&) noexcept;

  // Restore from a checkpoint. `params` must be those of the original run (the checkpoint stores
  // their fingerprint and refuses a mismatch). Throws InputError on a corrupt/truncated file.
  static Simulation restore(const std::string& checkpoint_path, const SimulationParams& params);
  void save_checkpoint(const std::string& path) const;  // atomic, versioned, checksummed

  // Advance one step. Returns false when the run has stopped (criterion reached or failure).
  bool step();
  bool stopped() const;
  // Runs until stopped; `on_sample` is called for each new sample (the first at t = 0).
  // `should_pause` is polled between steps; returning true returns early (state intact).
  void run(const std::function<void(const Sample&)>& on_sample,
           const std::function<bool()>& should_pause = {});

  Sample current_sample() const;    // observables now
  const std::vector<Sample>& samples() const;  // every sample taken so far (including restored)
  Summary summary() const;
  Configuration configuration() const;  // current positions (original particle order), box
  const SimulationParams& params() const;

  // The system and solution of the last evaluation (for tests and diagnostics).
  const QuasiStaticSystem& last_system() const;
  const Eigen::VectorXd& last_solution() const;
  long neighbor_rebuilds() const;

  struct Impl;

 private:
  explicit Simulation(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace sinter
