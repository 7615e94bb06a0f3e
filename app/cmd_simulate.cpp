// `sinter simulate`: one run from a packing file and a parameters JSON, samples to CSV.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <unistd.h>

#include "commands.hpp"
#include "sinter/campaign/study.hpp"
#include "sinter/configuration.hpp"
#include "sinter/sample_csv.hpp"
#include "sinter/simulation.hpp"

namespace sinter::app {

namespace {
struct SimulateOptions {
  std::string packing, params, out, checkpoint, final_configuration;
  int threads = 0;
};

void run_simulate(const SimulateOptions& o) {
  // Read and validate everything before writing anything.
  const Configuration packing = read_configuration(o.packing);
  SimulationParams p = campaign::simulation_params_from_json(campaign::parse_json_file(o.params), o.params);
  if (o.threads > 0) p.threads = o.threads;
  const std::filesystem::path out(o.out);
  if (out.has_parent_path() && !std::filesystem::is_directory(out.parent_path()))
    throw InputError(o.out + ": directory does not exist");
  if (!o.final_configuration.empty()) {
    // Checked before the run, so that a bad name does not cost a whole run (and writes nothing).
    const std::filesystem::path fc(o.final_configuration);
    if (fc.extension() != ".sinp" && fc.extension() != ".xyz")
      throw InputError("--final-configuration " + o.final_configuration +
                       ": the name must end in .sinp or .xyz (the format is chosen by it)");
    if (fc.has_parent_path() && !std::filesystem::is_directory(fc.parent_path()))
      throw InputError("--final-configuration " + o.final_configuration + ": directory does not exist");
  }
  Simulation sim = (!o.checkpoint.empty() && std::filesystem::exists(o.checkpoint))
                       ? Simulation::restore(o.checkpoint, p)
                       : Simulation(packing, p);
  std::ostringstream csv;
  write_samples_csv_header(csv);
  const bool tty = isatty(fileno(stderr));
  sim.run([&](const Sample& s) {
    std::fprintf(stderr, tty ? "\rt = %9.1f s  T = %7.1f K  density = %.4f  Z = %.3f   " :
                               "t = %.1f s  T = %.1f K  density = %.4f  Z = %.3f\n",
                 s.t_s, s.temperature_K, s.density, s.mean_z);
  });
  if (tty) std::fprintf(stderr, "\n");
  for (const Sample& s : sim.samples()) write_sample_csv_row(csv, s);
  write_file_atomic(o.out, csv.str());
  if (!o.checkpoint.empty()) sim.save_checkpoint(o.checkpoint);
  if (!o.final_configuration.empty()) write_configuration(sim.configuration(), o.final_configuration);
  const Summary sum = sim.summary();
  std::fprintf(stderr, "stopped: %s; %ld steps; final density %.4f, Z %.3f, t %.1f s; "
                       "out-of-table fraction %.3g; %ld solves, %ld CG iterations, %ld rejected steps, "
                       "%ld factorisations, %ld neighbour-list builds\n",
               sum.stop_reason.c_str(), sum.steps, sum.final_density, sum.final_mean_z,
               sum.final_time_s, sum.out_of_range_fraction, sum.solves, sum.cg_iterations_total,
               sum.rejected_steps, sum.factorizations, sum.neighbor_rebuilds);
  const auto oor = sum.out_of_range_classes.counts();
  const double per = sum.law_evaluations ? 1.0 / sum.law_evaluations : 0;
  std::string by_class;
  for (std::size_t k = 0; k < oor.size(); ++k) {
    char part[64];
    std::snprintf(part, sizeof part, "%s%s %.3g", k ? ", " : "", OutOfRangeClasses::kNames[k], oor[k] * per);
    by_class += part;
  }
  std::fprintf(stderr, "out-of-table by class (fractions of all law evaluations): %s\n", by_class.c_str());
  if (sum.failure != Failure::none)
    throw std::runtime_error("run failed (" + to_string(sum.failure) + "): " + sum.failure_message);
}
}  // namespace

void register_simulate(CLI::App& app) {
  auto o = std::make_shared<SimulateOptions>();
  CLI::App* cmd = app.add_subcommand("simulate", "One sintering run: packing + parameters -> CSV of samples");
  cmd->add_option("--packing", o->packing, "packing file (.sinp binary or extended .xyz)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--params", o->params, "parameters JSON (material, model, temperature, scheme, stop, output)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--out", o->out, "CSV of sampled observables")->required();
  cmd->add_option("--checkpoint", o->checkpoint, "continue from this checkpoint if it exists; save the final state there");
  cmd->add_option("--final-configuration", o->final_configuration,
                  "write the state at the end of the run (positions, radii, box) to this .sinp or .xyz "
                  "file, e.g. at the stop density");
  cmd->add_option("--threads", o->threads, "OpenMP threads (overrides the parameters)");
  cmd->callback([o] { run_simulate(*o); });
}

}  // namespace sinter::app
