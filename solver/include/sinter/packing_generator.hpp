#pragma once
// Green packings with a chosen initial coordination number (MODEL.md section 8, the paper's
// three steps): random placement at half radii, growth with short-range repulsion, relaxation
// with a long-range attraction stopped at the requested mean Z, removal of residual overlaps.
//
// Two extensions make the dense samples reachable (docs/model-choices.md, "Green packings"):
//  - step 2b, soft inflation: where the hard growth jams short of full size or leaves the mean Z
//    above Z0 - gap_trigger (mono-sized spheres at 0.630: Z ~ 6.5 after growth), the repulsion is
//    extended to (1 + gap_envelope)(r_i + r_j) and relaxed to force balance; the true spheres
//    keep gaps (Z ~ 2), which step 3 closes up to Z0, as in the paper where step 2 "results in
//    small coordination numbers" and step 3 raises them;
//  - extended attraction in step 3: when Z stalls, the pull reaches attraction_reach further and
//    the repulsion starts attraction_shell outside contact, so that the overlap removal does not
//    undo the contacts (log-normal spheres at 0.631, Z0 = 6).
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "sinter/configuration.hpp"

namespace sinter {

enum class SizeDistribution { mono, lognormal };

// The contact criterion eta every reader accepts: the generator, the params reader and the
// schemas (studies/schema/*.json, checked by test_params_json) must agree.
inline constexpr double kMinContactEta = 1, kMaxContactEta = 1.2;

// Part of every packing's identity (campaign/identity.cpp): bump it when generate_packing's
// output for given parameters changes.
inline constexpr const char* kPackingGeneratorVersion = "5";  // 2: soft inflation, extended attraction; 3: faster force pass and list (new bits); 4: looser step-2b relaxation, creep-started extended pull, culled list cells; 5: neighbour-list rows refreshed for the particles that moved, step-2b relaxation ladder, branch-free step-3 kernel

struct PackingParams {
  long n_particles = 1000;
  double density = 0.556;               // requested relative density; the box follows from it
  double target_z = 5;                  // requested mean coordination Z0 (eta criterion below)
  SizeDistribution distribution = SizeDistribution::mono;
  double median_radius_m = 75e-9;       // mono: the radius; log-normal: exp(mean of ln r)
  double sigma_ln = 0.30;               // SD of ln r (log-normal only)
  double truncation_sigma = 3;          // ln r truncated at +- this many sigma
  double contact_eta = 1.008;           // contact criterion r_ij < eta (r_i + r_j)
  std::uint64_t seed = 1;
  int threads = 1;
  double density_tolerance = 0.002;     // acceptance: |achieved - requested|
  double z_tolerance = 0.05;            // acceptance: |mean Z - target|
  double max_overlap_fraction = 0.005;  // acceptance: largest overlap / smaller radius

  // Protocol knobs (lengths in units of the median radius; forces in units of the repulsion
  // stiffness times the median radius). Defaults are what the twelve paper samples were made with.
  double growth_envelope = 0.02;        // step 2 grows radii to (1 + this) where not jammed, so
                                        // that gaps start wide and Z starts low
  double gap_envelope = 0.02;           // step 2b: soft inflation of the repulsion to (1 + this)(r_i + r_j)
                                        // when the growth jammed short of full size or left Z too high
                                        // (0 disables)
  double gap_trigger = 1;               // step 2b runs when the mean Z after growth > Z0 - this
  double attraction_range = 0.25;       // step 3: attraction acts while r_ij < (1 + this)(r_i + r_j)
  double attraction_force = 1e-3;       // step 3: attraction magnitude
  double attraction_shell = 0.004;      // step 3 extended (after a first stall of Z): the repulsion starts at
                                        // (1 + this)(r_i + r_j); must stay inside the contact band
  double attraction_reach = 2;          // step 3 extended: attraction also while r_ij < r_i + r_j + this
                                        // (capped by the box); shell = reach = 0: no extended attraction
  double removal_hold_force = 2e-5;     // overlap removal: weak attraction kept to hold contacts
  double step3_dt = 0.3;                // step 3 damped dynamics: time step (mass 1, stiffness 1); 0.2 until generator 5
  double step3_damping = 0.02;          // step 3: global viscous damping rate
  double min_growth_increment = 1e-4;   // step 2: stop growing when increments fall below this
  long growth_relax_budget = 1000;      // step 2: FIRE iterations per increment before it counts as jammed (2000 until generator 5: the jammed increment of the dense samples spent it all, and step 2b relaxes that state anyway)
  long max_iterations = 400000;         // step 3 budget before giving up (UnreachablePacking)
};

struct PackingProgress {
  int stage = 0;        // 1 placement, 2 growth, 3 attraction, 4 overlap removal
  long iteration = 0;
  double mean_z = 0;
  double max_overlap_fraction = 0;
};

// Throws UnreachablePacking (an InputError) naming the closest Z reached when the target cannot
// be met; never returns a packing outside the acceptance tolerances.
struct UnreachablePacking : InputError {
  double closest_z;
  UnreachablePacking(const std::string& what, double z) : InputError(what), closest_z(z) {}
};

// The N radii (metres) the generator uses for these parameters and seed, in draw order.
std::vector<double> draw_radii_m(const PackingParams& params);

// Throws InputError naming the parameter when `params` is out of range.
void validate_packing_params(const PackingParams& params);

Configuration generate_packing(const PackingParams& params,
                               const std::function<void(const PackingProgress&)>& progress = {});

// Contact statistics with the eta criterion (brute force over the cell list; exact).
struct CoordinationStats {
  double mean_z = 0;
  std::vector<long> histogram;  // histogram[k] = particles with Z = k
  double max_overlap_fraction = 0;  // max over pairs of (r_i + r_j - r_ij) / min(r_i, r_j)
};
CoordinationStats coordination_stats(const Configuration& c, double contact_eta);

}  // namespace sinter
