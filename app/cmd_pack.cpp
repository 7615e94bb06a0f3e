// `sinter pack`: make one green packing (the paper's three-step generator) and save it.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "commands.hpp"
#include "sinter/configuration.hpp"
#include "sinter/packing_generator.hpp"

namespace sinter::app {
namespace {

const char* stage_name(int stage) {
  switch (stage) {
    case 1: return "placement";
    case 2: return "growth";
    case 3: return "attraction";
    case 4: return "overlap removal";
  }
  return "?";
}

struct PackOptions {
  PackingParams p;
  std::string distribution = "mono";
  double median_radius_nm = 75;
  std::string out;
  bool quiet = false;
};

void run_pack(const PackOptions& o) {
  PackingParams p = o.p;
  p.median_radius_m = o.median_radius_nm * 1e-9;
  p.distribution = o.distribution == "lognormal" ? SizeDistribution::lognormal : SizeDistribution::mono;
  validate_packing_params(p);
  // Refuse a bad destination before spending minutes on the packing.
  const std::filesystem::path out(o.out);
  if (out.extension() != ".sinp" && out.extension() != ".xyz")
    throw InputError("--out " + o.out + ": the extension must be .sinp or .xyz");
  const auto dir = out.has_parent_path() ? out.parent_path() : std::filesystem::path(".");
  if (!std::filesystem::is_directory(dir))
    throw InputError("--out " + o.out + ": directory " + dir.string() + " does not exist");
  if (::access(dir.c_str(), W_OK) != 0) throw InputError("--out " + o.out + ": directory is not writable");

  const bool tty = ::isatty(STDERR_FILENO);
  auto last = std::chrono::steady_clock::now() - std::chrono::hours(1);
  int last_stage = 0;
  auto progress = [&](const PackingProgress& pr) {
    if (o.quiet) return;
    const auto now = std::chrono::steady_clock::now();
    // New stages always print; otherwise at most every 0.5 s on a terminal, 5 s in a log.
    const auto every = tty ? std::chrono::milliseconds(500) : std::chrono::milliseconds(5000);
    if (pr.stage == last_stage && now - last < every) return;
    last = now;
    last_stage = pr.stage;
    std::fprintf(stderr, "%sstage %d %-15s iteration %8ld  Z %.3f  overlap %.2e%s", tty ? "\r" : "", pr.stage,
                 stage_name(pr.stage), pr.iteration, pr.mean_z, pr.max_overlap_fraction, tty ? "   " : "\n");
    std::fflush(stderr);
  };
  Configuration c;
  try {
    c = generate_packing(p, progress);
  } catch (...) {
    if (tty && !o.quiet) std::fprintf(stderr, "\n");
    throw;
  }
  if (tty && !o.quiet) std::fprintf(stderr, "\n");
  write_configuration(c, o.out);
  std::fprintf(stderr, "wrote %s: N %zu, density %s, mean Z %s, largest overlap %s, %s s\n", o.out.c_str(), c.size(),
               c.meta["density"].c_str(), c.meta["mean_z"].c_str(), c.meta["max_overlap_fraction"].c_str(),
               c.meta["time_s.total"].c_str());
}

}  // namespace

void register_pack(CLI::App& app) {
  auto o = std::make_shared<PackOptions>();
  auto* cmd = app.add_subcommand("pack", "Generate a green packing at a requested density and mean Z0");
  cmd->add_option("--n", o->p.n_particles, "Number of particles")->required()->check(CLI::Range(2L, 100000000L));
  cmd->add_option("--density", o->p.density, "Relative density (solid volume / box volume)")->required();
  cmd->add_option("--z0", o->p.target_z, "Requested mean coordination number (contact: r_ij < eta (r_i + r_j))")
      ->required();
  cmd->add_option("--distribution", o->distribution, "Particle sizes")
      ->check(CLI::IsMember({"mono", "lognormal"}))
      ->capture_default_str();
  cmd->add_option("--median-radius-nm", o->median_radius_nm, "Radius (mono) or median radius (log-normal), nm")
      ->capture_default_str();
  cmd->add_option("--sigma-ln", o->p.sigma_ln, "SD of ln r (log-normal)")->capture_default_str();
  cmd->add_option("--truncation", o->p.truncation_sigma, "Truncate ln r at +- this many SD")->capture_default_str();
  cmd->add_option("--eta", o->p.contact_eta, "Contact criterion factor")->capture_default_str();
  cmd->add_option("--seed", o->p.seed, "Random seed")->capture_default_str();
  cmd->add_option("--threads", o->p.threads, "OpenMP threads (results do not depend on it)")->capture_default_str();
  cmd->add_option("--attraction-force", o->p.attraction_force, "Step-3 attraction (reduced units)")
      ->capture_default_str();
  cmd->add_option("--attraction-range", o->p.attraction_range, "Step-3 attraction range, fraction of r_i + r_j")
      ->capture_default_str();
  cmd->add_option("--step3-dt", o->p.step3_dt, "Step-3 damped dynamics: time step (reduced units)")
      ->capture_default_str();
  cmd->add_option("--step3-damping", o->p.step3_damping, "Step-3 damped dynamics: viscous damping rate")
      ->capture_default_str();
  cmd->add_option("--growth-envelope", o->p.growth_envelope, "Step-2 growth beyond full radii where unjammed")
      ->capture_default_str();
  cmd->add_option("--gap-envelope", o->p.gap_envelope,
                  "Step-2b soft inflation of the repulsion, fraction of r_i + r_j (0: none)")
      ->capture_default_str();
  cmd->add_option("--attraction-shell", o->p.attraction_shell,
                  "Extended step 3: repulsion starts this fraction of r_i + r_j outside contact")
      ->capture_default_str();
  cmd->add_option("--attraction-reach", o->p.attraction_reach,
                  "Extended step 3: extra attraction reach, median radii (capped by the box)")
      ->capture_default_str();
  cmd->add_option("--max-iterations", o->p.max_iterations, "Step-3 iteration budget")->capture_default_str();
  cmd->add_option("--out", o->out, "Output file (.sinp binary or .xyz extended XYZ)")->required();
  cmd->add_flag("--quiet", o->quiet, "No progress lines");
  cmd->callback([o] { run_pack(*o); });
}

}  // namespace sinter::app
