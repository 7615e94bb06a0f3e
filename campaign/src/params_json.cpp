// SimulationParams and PackingParams <-> JSON. The JSON mirrors the structs key for key, SI units,
// except temperatures in degrees Celsius and ramp rates in K/min (as a user writes them).
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "json_reader.hpp"
#include "sinter/campaign/study.hpp"

namespace sinter::campaign {

using detail::fail;
using detail::ObjectReader;
using detail::Range;
using nlohmann::json;

namespace {

constexpr double kZeroCelsius_K = 273.15;
constexpr long kMaxExactInteger = 9007199254740992L;  // 2^53: integers beyond are not doubles

const std::initializer_list<std::pair<const char*, ModelVariant>> kVariants{
    {"variable_z", ModelVariant::variable_z}, {"constant_z8", ModelVariant::constant_z8}};
const std::initializer_list<std::pair<const char*, ContactZ>> kContactZ{
    {"pair_mean", ContactZ::pair_mean},
    {"global_mean", ContactZ::global_mean},
    {"fixed", ContactZ::fixed}};
const std::initializer_list<std::pair<const char*, TableExtrapolation>> kTableExtrapolation{
    {"linear", TableExtrapolation::linear}, {"hold_force", TableExtrapolation::hold_force}};
const std::initializer_list<std::pair<const char*, BranchSwitch>> kBranchSwitch{
    {"ramp", BranchSwitch::ramp}, {"jump", BranchSwitch::jump}};
const std::initializer_list<std::pair<const char*, ZExtrapolationBranch>> kZExtrapolationBranch{
    {"open_pores", ZExtrapolationBranch::open_pores}, {"switched", ZExtrapolationBranch::switched}};
const std::initializer_list<std::pair<const char*, SizeMapping>> kSizeMapping{
    {"overlap", SizeMapping::overlap}, {"paper_literal", SizeMapping::paper_literal}};
const std::initializer_list<std::pair<const char*, TangentialLaw>> kTangentialLaw{
    {"martin", TangentialLaw::martin}, {"scaled_normal", TangentialLaw::scaled_normal}};
const std::initializer_list<std::pair<const char*, Integrator>> kIntegrators{
    {"euler", Integrator::euler}, {"heun", Integrator::heun}};
const std::initializer_list<std::pair<const char*, StepControl>> kStepControl{
    {"error", StepControl::error}, {"strain", StepControl::strain}};
const std::initializer_list<std::pair<const char*, Preconditioner>> kPreconditioners{
    {"block_jacobi", Preconditioner::block_jacobi}, {"cholesky", Preconditioner::cholesky},
    {"incomplete_cholesky", Preconditioner::incomplete_cholesky}};
const std::initializer_list<std::pair<const char*, StartRates>> kStartRates{
    {"solved", StartRates::solved}, {"predicted", StartRates::predicted}};
const std::initializer_list<std::pair<const char*, ErrorContacts>> kErrorContacts{
    {"not_held", ErrorContacts::not_held}, {"all", ErrorContacts::all}};
const std::initializer_list<std::pair<const char*, MassScaling>> kMassScaling{
    {"adaptive", MassScaling::adaptive}, {"density", MassScaling::density}};
const std::initializer_list<std::pair<const char*, SizeDistribution>> kDistributions{
    {"mono", SizeDistribution::mono}, {"lognormal", SizeDistribution::lognormal}};

constexpr Range kPsi{0, 90, true, false, "a dihedral angle in (0, 90] degrees"};
constexpr Range kEta{kMinContactEta, kMaxContactEta, false, false, "a contact criterion in [1, 1.2]"};
constexpr Range kZ{1, 12, false, false, "a coordination number in [1, 12]"};
constexpr Range kStrain{0, 0.1, true, false, "a number in (0, 0.1]"};
constexpr Range kStopDensity{0, 1, false, true, "a density in [0, 1) (0: off)"};
constexpr Range kPackingDensity{0, 0.74, true, true, "a relative density in (0, 0.74)"};
constexpr Range kSigmaLn{0, 2, false, true, "a number in [0, 2)"};
constexpr Range kTruncation{0, 10, true, false, "a number in (0, 10]"};
constexpr Range kEnvelope{0, 0.5, false, true, "a number in [0, 0.5)"};
constexpr Range kAttractionRange{0, 2, false, false, "a number in [contact_eta - 1, 2]"};
constexpr Range kAttractionForce{0, 0.1, true, true, "a number in (0, 0.1)"};
constexpr Range kFraction{0, 1, false, false, "a number in [0, 1]"};
constexpr Range kCelsius{-kZeroCelsius_K, detail::kInf, true, true,
                         "a temperature in degrees C above absolute zero (> -273.15)"};

// The shortest decimal d with forward(d) == target, so that a user's 1150 C comes back as 1150
// and not 1150.0000000000002 after C -> K -> C: to_json then emits the values as given.
double shortest_preimage(double approx, double target, double (*forward)(double)) {
  for (int digits = 1; digits <= 17; ++digits) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*g", digits, approx);
    double d = std::strtod(buf, nullptr);
    if (forward(d) == target) return d;
  }
  return approx;
}
double celsius_to_kelvin(double c) { return c + kZeroCelsius_K; }
double per_min_to_per_s(double r) { return r / 60.0; }
double kelvin_to_celsius(double k) {
  return shortest_preimage(k - kZeroCelsius_K, k, celsius_to_kelvin);
}
double per_s_to_per_min(double r) { return shortest_preimage(r * 60.0, r, per_min_to_per_s); }

void read_material(ObjectReader& r, Material& m) {
  r.number("surface_energy_J_m2", m.surface_energy_J_m2, detail::kPositive);
  r.number("atomic_volume_m3", m.atomic_volume_m3, detail::kPositive);
  r.number("dDb0_m3_s", m.dDb0_m3_s, detail::kPositive);
  r.number("Qb_J_mol", m.Qb_J_mol, detail::kNonNegative);
  r.number("tangential_viscosity_mu", m.tangential_viscosity_mu, detail::kNonNegative);
  r.number("solid_density_kg_m3", m.solid_density_kg_m3, detail::kPositive);
  r.number("dihedral_psi_deg", m.dihedral_psi_deg, kPsi);
  r.finish();
}

void read_model(ObjectReader& r, ModelOptions& m) {
  r.enumeration("variant", m.variant, kVariants);
  r.enumeration("contact_z", m.contact_z, kContactZ);
  r.number("z_fixed", m.z_fixed, kZ);
  r.enumeration("size_mapping", m.size_mapping, kSizeMapping);
  r.enumeration("tangential_law", m.tangential_law, kTangentialLaw);
  r.number("contact_eta", m.contact_eta, kEta);
  r.string("table_path", m.table_path);
  r.enumeration("table_extrapolation", m.table_extrapolation, kTableExtrapolation);
  r.enumeration("branch_switch", m.branch_switch, kBranchSwitch);
  r.enumeration("z_extrapolation_branch", m.z_extrapolation_branch, kZExtrapolationBranch);
  r.finish();
  // constant_z8 is the old model (Z = 8 on every contact): resolve it to what runs, so that the
  // run's identity and record say so and contact_z/z_fixed cannot make two ids for one run.
  if (m.variant == ModelVariant::constant_z8) {
    m.contact_z = ContactZ::fixed;
    m.z_fixed = 8;
  }
}

void read_temperature(ObjectReader& r, TemperatureProgramSpec& t) {
  double start_C = kelvin_to_celsius(t.start_K);
  if (r.number("start_C", start_C, kCelsius)) t.start_K = celsius_to_kelvin(start_C);
  const json* segs = r.raw("segments");
  r.finish();
  if (!segs) return;
  const std::string seg_ptr = r.pointer("segments");
  if (!segs->is_array() || segs->empty())
    fail(r.where(), seg_ptr,
         "a non-empty array of segments ({\"ramp_K_per_min\", \"to_C\"} or {\"hold_s\"}; "
         "isothermal: [{\"hold_s\": 0}])",
         *segs);
  t.segments.clear();
  for (std::size_t i = 0; i < segs->size(); ++i) {
    ObjectReader s((*segs)[i], r.where(), detail::pointer_append(seg_ptr, i));
    TemperatureSegment seg;
    const bool last = i + 1 == segs->size();
    if (s.has("hold_s")) {
      seg.kind = TemperatureSegment::hold;
      s.number("hold_s", seg.duration_s, detail::kNonNegative);
      s.finish();
      if (seg.duration_s == 0 && !last)
        fail(r.where(), s.pointer("hold_s"),
             "a duration > 0 (0 means forever, allowed only in the last segment)", "0");
    } else {
      seg.kind = TemperatureSegment::ramp;
      double rate = 0, to_C = 0;
      const bool has_rate = s.number("ramp_K_per_min", rate, detail::kPositive);
      const bool has_target = s.number("to_C", to_C, kCelsius);
      if (!has_rate || !has_target) {
        s.finish();  // an unknown key is the likelier mistake: report it first
        fail(r.where(), s.pointer(),
             "a segment {\"ramp_K_per_min\": > 0, \"to_C\": ...} or {\"hold_s\": >= 0}",
             (*segs)[i]);
      }
      s.finish();
      seg.rate_K_s = per_min_to_per_s(rate);
      seg.target_K = celsius_to_kelvin(to_C);
    }
    t.segments.push_back(seg);
  }
}

void read_quasi_static(ObjectReader& r, QuasiStaticOptions& q) {
  r.enumeration("step_control", q.step_control, kStepControl);
  r.number("error_tolerance", q.error_tolerance, detail::kPositive);
  r.enumeration("preconditioner", q.preconditioner, kPreconditioners);
  r.enumeration("start_rates", q.start_rates, kStartRates);
  r.enumeration("error_contacts", q.error_contacts, kErrorContacts);
  r.number("max_step_strain", q.max_step_strain, kStrain);
  r.number("max_dT_per_step_K", q.max_dT_per_step_K, detail::kNonNegative);
  r.number("cg_tolerance", q.cg_tolerance, detail::kUnit);
  r.integer("cg_max_iterations", q.cg_max_iterations, 1, 100000000);
  r.number("background_drag", q.background_drag, detail::kNonNegative);
  r.number("rotational_drag", q.rotational_drag, detail::kNonNegative);
  r.enumeration("integrator", q.integrator, kIntegrators);
  r.number("max_dt_s", q.max_dt_s, detail::kPositive);
  r.finish();
}

void read_explicit(ObjectReader& r, ExplicitOptions& e) {
  r.enumeration("mass_scaling", e.mass_scaling, kMassScaling);
  r.number("mass_scale", e.mass_scale, detail::kPositive);
  r.number("max_step_strain", e.max_step_strain, kStrain);
  r.number("fixed_dt_s", e.fixed_dt_s, detail::kNonNegative);
  r.number("max_dT_per_step_K", e.max_dT_per_step_K, detail::kPositive);
  r.number("max_dt_s", e.max_dt_s, detail::kPositive);
  r.number("background_drag", e.background_drag, detail::kNonNegative);
  r.number("inertia_ratio_limit", e.inertia_ratio_limit, detail::kPositive);
  r.finish();
}

json temperature_json(const TemperatureProgramSpec& t) {
  json segs = json::array();
  for (const auto& s : t.segments) {
    if (s.kind == TemperatureSegment::ramp)
      segs.push_back({{"ramp_K_per_min", per_s_to_per_min(s.rate_K_s)},
                      {"to_C", kelvin_to_celsius(s.target_K)}});
    else
      segs.push_back({{"hold_s", s.duration_s}});
  }
  return {{"start_C", kelvin_to_celsius(t.start_K)}, {"segments", segs}};
}

}  // namespace

namespace detail {
// Reads a (possibly partial) params object located at `pointer` in `where`, on top of `p`.
void read_simulation_params(const json& j, const std::string& where, const std::string& pointer,
                            SimulationParams& p) {
  ObjectReader r(j, where, pointer);
  auto section = [&](const char* key, auto&& read) {
    if (const json* v = r.raw(key)) {
      ObjectReader sub(*v, where, r.pointer(key));
      read(sub);
    }
  };
  section("material", [&](ObjectReader& s) { read_material(s, p.material); });
  section("model", [&](ObjectReader& s) { read_model(s, p.model); });
  section("temperature", [&](ObjectReader& s) { read_temperature(s, p.temperature); });
  r.enumeration("scheme", p.scheme,
                {{"quasi_static", std::string("quasi_static")},
                 {"explicit", std::string("explicit")}});
  section("quasi_static", [&](ObjectReader& s) { read_quasi_static(s, p.quasi_static); });
  section("explicit", [&](ObjectReader& s) { read_explicit(s, p.explicit_scheme); });
  r.number("applied_pressure_Pa", p.applied_pressure_Pa, kAny);
  section("stop", [&](ObjectReader& s) {
    s.number("density", p.stop.density, kStopDensity);
    s.number("time_s", p.stop.time_s, kNonNegative);
    s.integer("steps", p.stop.steps, 0, kMaxExactInteger);
    s.finish();
  });
  section("output", [&](ObjectReader& s) {
    s.number("every_density", p.output.every_density, kNonNegative);
    s.number("every_time_s", p.output.every_time_s, kNonNegative);
    s.number("early_every_density", p.output.early_every_density, kNonNegative);
    s.number("early_window_density", p.output.early_window_density, kNonNegative);
    s.finish();
  });
  r.integer("threads", p.threads, 1, 1024);
  r.number("neighbor_skin_fraction", p.neighbor_skin_fraction, kFraction);
  r.integer("sort_every_rebuilds", p.sort_every_rebuilds, 0, 1000000);
  r.finish();
}

// Whole-run checks that no single key can make.
void check_simulation_params(const SimulationParams& p, const std::string& where,
                             const std::string& pointer) {
  const std::string segs = pointer_append(pointer_append(pointer, "temperature"), "segments");
  double current_K = p.temperature.start_K;
  for (std::size_t i = 0; i < p.temperature.segments.size(); ++i) {
    const auto& seg = p.temperature.segments[i];
    if (seg.kind != TemperatureSegment::ramp) continue;
    if (!(seg.target_K > current_K))
      fail(where, pointer_append(pointer_append(segs, i), "to_C"),
           "a temperature above the previous one, " +
               number_text(kelvin_to_celsius(current_K)) +
               " C (ramps heat; cooling is not supported)",
           number_text(kelvin_to_celsius(seg.target_K)));
    current_K = seg.target_K;
  }
  const auto& last = p.temperature.segments.back();
  const bool forever = last.kind == TemperatureSegment::hold && last.duration_s == 0;
  if (forever && p.stop.density == 0 && p.stop.time_s == 0 && p.stop.steps == 0)
    fail(where, pointer_append(pointer, "stop"),
         "a stop criterion (stop.density, stop.time_s or stop.steps > 0): the temperature "
         "program holds forever",
         "none");
}
}  // namespace detail

SimulationParams simulation_params_from_json(const json& j, const std::string& where) {
  SimulationParams p;
  detail::read_simulation_params(j, where, "", p);
  detail::check_simulation_params(p, where, "");
  return p;
}

namespace {
// The early-sampling keys are written only when it is on: the parameters, and so the run ids,
// of every run without it stay what they were before the option existed.
json output_json(const OutputOptions& o) {
  json j = {{"every_density", o.every_density}, {"every_time_s", o.every_time_s}};
  if (o.early_every_density > 0) {
    j["early_every_density"] = o.early_every_density;
    j["early_window_density"] = o.early_window_density;
  }
  return j;
}
}  // namespace

json to_json(const SimulationParams& p) {
  using detail::enum_name;
  const auto& m = p.material;
  const auto& o = p.model;
  const auto& q = p.quasi_static;
  json j = {
      {"material",
       {{"surface_energy_J_m2", m.surface_energy_J_m2},
        {"atomic_volume_m3", m.atomic_volume_m3},
        {"dDb0_m3_s", m.dDb0_m3_s},
        {"Qb_J_mol", m.Qb_J_mol},
        {"tangential_viscosity_mu", m.tangential_viscosity_mu},
        {"solid_density_kg_m3", m.solid_density_kg_m3},
        {"dihedral_psi_deg", m.dihedral_psi_deg}}},
      {"model",
       {{"variant", enum_name(o.variant, kVariants)},
        {"contact_z", enum_name(o.contact_z, kContactZ)},
        {"z_fixed", o.z_fixed},
        {"size_mapping", enum_name(o.size_mapping, kSizeMapping)},
        {"tangential_law", enum_name(o.tangential_law, kTangentialLaw)},
        {"contact_eta", o.contact_eta},
        {"table_path", o.table_path}}},
      {"temperature", temperature_json(p.temperature)},
      {"scheme", p.scheme},
      {"quasi_static",
       {{"step_control", enum_name(q.step_control, kStepControl)},
        {"error_tolerance", q.error_tolerance},
        {"preconditioner", enum_name(q.preconditioner, kPreconditioners)},
        {"max_step_strain", q.max_step_strain},
        {"max_dT_per_step_K", q.max_dT_per_step_K},
        {"cg_tolerance", q.cg_tolerance},
        {"cg_max_iterations", q.cg_max_iterations},
        {"background_drag", q.background_drag},
        {"integrator", enum_name(q.integrator, kIntegrators)},
        {"max_dt_s", q.max_dt_s}}},
      {"explicit",
       {{"mass_scaling", enum_name(p.explicit_scheme.mass_scaling, kMassScaling)},
        {"mass_scale", p.explicit_scheme.mass_scale},
        {"max_step_strain", p.explicit_scheme.max_step_strain},
        {"fixed_dt_s", p.explicit_scheme.fixed_dt_s},
        {"max_dT_per_step_K", p.explicit_scheme.max_dT_per_step_K},
        {"max_dt_s", p.explicit_scheme.max_dt_s},
        {"background_drag", p.explicit_scheme.background_drag},
        {"inertia_ratio_limit", p.explicit_scheme.inertia_ratio_limit}}},
      {"applied_pressure_Pa", p.applied_pressure_Pa},
      {"stop", {{"density", p.stop.density}, {"time_s", p.stop.time_s}, {"steps", p.stop.steps}}},
      {"output", output_json(p.output)},
      {"threads", p.threads},
      {"neighbor_skin_fraction", p.neighbor_skin_fraction},
      {"sort_every_rebuilds", p.sort_every_rebuilds}};
  // Written only when not the default: the parameters, and so the run ids, of every run without
  // it stay what they were before the option existed.
  if (q.start_rates != StartRates::solved) j["quasi_static"]["start_rates"] = enum_name(q.start_rates, kStartRates);
  if (q.error_contacts != ErrorContacts::not_held)
    j["quasi_static"]["error_contacts"] = enum_name(q.error_contacts, kErrorContacts);
  if (q.rotational_drag != QuasiStaticOptions{}.rotational_drag) j["quasi_static"]["rotational_drag"] = q.rotational_drag;
  if (o.table_extrapolation != TableExtrapolation::linear)
    j["model"]["table_extrapolation"] = enum_name(o.table_extrapolation, kTableExtrapolation);
  if (o.branch_switch != BranchSwitch::ramp) j["model"]["branch_switch"] = enum_name(o.branch_switch, kBranchSwitch);
  if (o.z_extrapolation_branch != ZExtrapolationBranch::open_pores)
    j["model"]["z_extrapolation_branch"] = enum_name(o.z_extrapolation_branch, kZExtrapolationBranch);
  return j;
}

json every_parameter_key() {
  SimulationParams p;  // each key that to_json writes only when not the default, switched on
  p.quasi_static.start_rates = StartRates::predicted;
  p.quasi_static.error_contacts = ErrorContacts::all;
  p.quasi_static.rotational_drag = 0;
  p.model.table_extrapolation = TableExtrapolation::hold_force;
  p.model.branch_switch = BranchSwitch::jump;
  p.model.z_extrapolation_branch = ZExtrapolationBranch::switched;
  p.output.early_every_density = 1e-4;
  return to_json(p);
}

namespace {
// The generator's protocol knobs (packing_generator.hpp), in one table for reader, writer and
// the study's "packing" section: a knob added there is one line here.
struct DoubleKnob {
  const char* key;
  double PackingParams::*member;
  Range range;
};
struct LongKnob {
  const char* key;
  long PackingParams::*member;
  long lo, hi;
};
const DoubleKnob kDoubleKnobs[] = {
    {"growth_envelope", &PackingParams::growth_envelope, kEnvelope},
    {"attraction_range", &PackingParams::attraction_range, kAttractionRange},
    {"attraction_force", &PackingParams::attraction_force, kAttractionForce},
    {"removal_hold_force", &PackingParams::removal_hold_force, detail::kNonNegative},
    {"step3_dt", &PackingParams::step3_dt, detail::kPositive},
    {"step3_damping", &PackingParams::step3_damping, detail::kNonNegative},
    {"min_growth_increment", &PackingParams::min_growth_increment, detail::kPositive},
    {"gap_envelope", &PackingParams::gap_envelope, detail::kNonNegative},
    {"gap_trigger", &PackingParams::gap_trigger, detail::kNonNegative},
    {"attraction_shell", &PackingParams::attraction_shell, detail::kNonNegative},
    {"attraction_reach", &PackingParams::attraction_reach, detail::kNonNegative},
};
const LongKnob kLongKnobs[] = {
    {"growth_relax_budget", &PackingParams::growth_relax_budget, 1, kMaxExactInteger},
    {"max_iterations", &PackingParams::max_iterations, 1, kMaxExactInteger},
};
}  // namespace

std::vector<std::string> detail::packing_common_keys() {
  std::vector<std::string> keys{"contact_eta", "density_tolerance", "z_tolerance",
                                "max_overlap_fraction", "threads"};
  for (const auto& k : kDoubleKnobs) keys.push_back(k.key);
  for (const auto& k : kLongKnobs) keys.push_back(k.key);
  return keys;
}

PackingParams packing_params_from_json(const json& j, const std::string& where) {
  PackingParams p;
  ObjectReader r(j, where, "");
  r.integer("n_particles", p.n_particles, 2, 100000000);
  r.number("density", p.density, kPackingDensity);
  r.number("target_z", p.target_z, kZ);
  r.enumeration("distribution", p.distribution, kDistributions);
  r.number("median_radius_m", p.median_radius_m, detail::kPositive);
  r.number("sigma_ln", p.sigma_ln, kSigmaLn);
  r.number("truncation_sigma", p.truncation_sigma, kTruncation);
  r.number("contact_eta", p.contact_eta, kEta);
  long seed = static_cast<long>(p.seed);
  r.integer("seed", seed, 0, kMaxExactInteger - 1);  // seeds stay exact under the number policy
  p.seed = static_cast<std::uint64_t>(seed);
  r.integer("threads", p.threads, 1, 1024);
  r.number("density_tolerance", p.density_tolerance, detail::kPositive);
  r.number("z_tolerance", p.z_tolerance, detail::kPositive);
  r.number("max_overlap_fraction", p.max_overlap_fraction, detail::kUnit);
  for (const auto& k : kDoubleKnobs) r.number(k.key, p.*k.member, k.range);
  for (const auto& k : kLongKnobs) r.integer(k.key, p.*k.member, k.lo, k.hi);
  r.finish();
  if (p.distribution == SizeDistribution::lognormal && p.sigma_ln <= 0)
    fail(where, "/sigma_ln", "a spread > 0 for a lognormal distribution", json(p.sigma_ln));
  if (p.attraction_range < p.contact_eta - 1)
    fail(where, "/attraction_range", kAttractionRange.text, json(p.attraction_range));
  try {
    validate_packing_params(p);  // the generator's own rules, so that none fails only at run time
  } catch (const InputError& e) {
    throw InputError(where + ": " + e.what());
  }
  return p;
}

json to_json(const PackingParams& p) {
  json j = {{"n_particles", p.n_particles},
            {"density", p.density},
            {"target_z", p.target_z},
            {"distribution", detail::enum_name(p.distribution, kDistributions)},
            {"median_radius_m", p.median_radius_m},
            {"sigma_ln", p.sigma_ln},
            {"truncation_sigma", p.truncation_sigma},
            {"contact_eta", p.contact_eta},
            {"seed", p.seed},
            {"threads", p.threads},
            {"density_tolerance", p.density_tolerance},
            {"z_tolerance", p.z_tolerance},
            {"max_overlap_fraction", p.max_overlap_fraction}};
  for (const auto& k : kDoubleKnobs) j[k.key] = p.*k.member;
  for (const auto& k : kLongKnobs) j[k.key] = p.*k.member;
  return j;
}

}  // namespace sinter::campaign
