// Params JSON <-> SimulationParams / PackingParams: defaults, round trips, and bad input that
// names the file, the JSON Pointer and the expectation.
#include <gtest/gtest.h>

#include <fstream>
#include <functional>
#include <iterator>

#include "../campaign/src/study_document.hpp"  // white box: the shipped params schema
#include "sinter/campaign/study.hpp"

using namespace sinter;
using namespace sinter::campaign;
using nlohmann::json;

namespace {
// The message of the InputError that parsing `text` throws ("" when none is thrown).
std::string error_of(const std::string& text) {
  try {
    simulation_params_from_json(json::parse(text), "run.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(ParamsJson, EmptyObjectGivesTheStructDefaults) {
  EXPECT_EQ(to_json(simulation_params_from_json(json::object(), "x")), to_json(SimulationParams{}));
}

TEST(ParamsJson, ResolvedDefaultsMatchGoldenLayout) {
  // Every key, as documented: a change here changes every run id (update the golden on purpose).
  std::ifstream in(std::string(SINTER_TEST_DIR) + "/golden/identity.json");
  const json g = json::parse(in);
  EXPECT_EQ(to_json(SimulationParams{}), g["defaults"]["params"]);
  EXPECT_EQ(canonical_json(to_json(SimulationParams{})), g["defaults"]["canonical"]);
}

TEST(ParamsJson, RoundTripIsExactAndTemperaturesComeBackAsGiven) {
  const json in = json::parse(R"({
    "material": {"surface_energy_J_m2": 1.2, "dihedral_psi_deg": 55},
    "model": {"contact_z": "global_mean", "size_mapping": "paper_literal",
              "tangential_law": "scaled_normal", "contact_eta": 1.01, "table_path": "t.csv"},
    "temperature": {"start_C": 1234.5, "segments": [{"ramp_K_per_min": 7.3, "to_C": 1300.1},
                    {"hold_s": 600}, {"ramp_K_per_min": 3, "to_C": 1400}, {"hold_s": 0}]},
    "scheme": "explicit",
    "explicit": {"mass_scaling": "density", "mass_scale": 1e6, "fixed_dt_s": 1e-3},
    "quasi_static": {"max_step_strain": 3e-4, "integrator": "heun", "cg_max_iterations": 500.0},
    "applied_pressure_Pa": -1e5, "stop": {"density": 0.8, "time_s": 100, "steps": 7},
    "output": {"every_density": 0.01, "every_time_s": 5},
    "threads": 2, "neighbor_skin_fraction": 0.1, "sort_every_rebuilds": 0})");
  const SimulationParams p = simulation_params_from_json(in, "x");
  EXPECT_EQ(p.temperature.segments.size(), 4u);
  // Kelvin within 1 ulp-ish of the Celsius + 273.15 sum (same expression, so exactly equal).
  EXPECT_EQ(p.temperature.start_K, 1234.5 + 273.15);
  EXPECT_EQ(p.temperature.segments[0].rate_K_s, 7.3 / 60.0);
  EXPECT_EQ(p.quasi_static.cg_max_iterations, 500);
  EXPECT_EQ(p.scheme, "explicit");
  const json out = to_json(p);
  EXPECT_EQ(out["temperature"], in["temperature"]);  // exact: as given, not 1234.5000000000002
  EXPECT_EQ(to_json(simulation_params_from_json(out, "x")), out);
  EXPECT_EQ(p.explicit_scheme.mass_scaling, MassScaling::density);
  for (const char* key : {"material", "model", "quasi_static", "explicit", "stop", "output"})
    for (const auto& [k, v] : in[key].items()) EXPECT_EQ(out[key][k], v) << key << "." << k;
}

TEST(ParamsJson, ConstantZ8ResolvesToFixedZ8) {
  const SimulationParams p = simulation_params_from_json(
      json::parse(R"({"model": {"variant": "constant_z8", "contact_z": "pair_mean"}})"), "x");
  EXPECT_EQ(p.model.contact_z, ContactZ::fixed);
  EXPECT_EQ(p.model.z_fixed, 8);
}

TEST(ParamsJson, ErrorsNameFilePointerAndExpectation) {
  struct Case {
    const char* text;
    std::vector<const char*> parts;
  } cases[] = {
      {R"({"quasi_static": {"cg_tol": 1}})",
       {"run.json: /quasi_static/cg_tol: expected one of the keys", "cg_tolerance",
        "got the unknown key \"cg_tol\""}},
      {R"({"material": {"dDb0_m3_s": "big"}})",
       {"run.json: /material/dDb0_m3_s: expected a number > 0, got the string \"big\""}},
      {R"({"material": {"dDb0_m3_s": -1}})",
       {"run.json: /material/dDb0_m3_s: expected a number > 0, got the number -1"}},
      {R"({"model": {"variant": "z6"}})",
       {"run.json: /model/variant: expected one of \"variable_z\" \"constant_z8\"", "\"z6\""}},
      {R"({"quasi_static": {"cg_max_iterations": 10.5}})",
       {"run.json: /quasi_static/cg_max_iterations: expected a whole number"}},
      {R"({"threads": 0})", {"run.json: /threads: expected a whole number in [1, 1024]"}},
      {R"({"stop": {"density": 1.2}})", {"run.json: /stop/density: expected a density in [0, 1)"}},
      {R"({"temperature": {"segments": [{"hold_s": 0}, {"ramp_K_per_min": 5, "to_C": 1400}]}})",
       {"run.json: /temperature/segments/0/hold_s: expected a duration > 0"}},
      {R"({"temperature": {"segments": [{"ramp_K_per_min": 5}]}})",
       {"run.json: /temperature/segments/0: expected a segment"}},
      {R"({"temperature": {"segments": [{"ramp_K_per_min": 5, "to_C": 1300, "x": 1}]}})",
       {"run.json: /temperature/segments/0/x: expected one of the keys"}},
      {R"({"temperature": {"start_C": 1400}})",
       {"run.json: /temperature/segments/0/to_C: expected a temperature above the previous one, "
        "1400 C"}},
      {R"({"temperature": {"segments": []}})",
       {"run.json: /temperature/segments: expected a non-empty array"}},
      {R"({"stop": {"density": 0}})", {"run.json: /stop: expected a stop criterion"}},
      {R"({"explicit": {"mass_scaling": "huge"}})",
       {"run.json: /explicit/mass_scaling: expected one of \"adaptive\" \"density\""}},
      {R"({"explicit": {"dt": 1}})", {"run.json: /explicit/dt: expected one of the keys"}},
      {R"({"scheme": "implicit"})", {"run.json: /scheme: expected one of \"quasi_static\""}},
      {R"([1, 2])", {"run.json: (root): expected an object, got an array of 2"}},
  };
  for (const auto& c : cases) {
    const std::string msg = error_of(c.text);
    for (const char* part : c.parts) EXPECT_NE(msg.find(part), std::string::npos) << c.text << "\n -> " << msg;
  }
}

TEST(PackingJson, RoundTripAndErrors) {
  PackingParams p;
  p.distribution = SizeDistribution::lognormal;
  p.seed = (std::uint64_t(1) << 53) - 1;
  p.n_particles = 33000;
  const json j = to_json(p);
  EXPECT_EQ(to_json(packing_params_from_json(j, "x")), j);
  auto msg = [](const char* text) {
    try {
      packing_params_from_json(json::parse(text), "pack.json");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(msg(R"({"density": 0.8})").find("pack.json: /density: expected a relative density in (0, 0.74)"),
            std::string::npos);
  EXPECT_NE(msg(R"({"target_z": -1})").find("pack.json: /target_z: expected a coordination number in [1, 12]"),
            std::string::npos);
  EXPECT_NE(msg(R"({"seed": 1e17})").find("pack.json: /seed: expected a whole number"),
            std::string::npos);
  EXPECT_NE(msg(R"({"nparticles": 3})").find("pack.json: /nparticles: expected one of the keys"),
            std::string::npos);
}

TEST(ParamsJson, StructSizesTripWireForNewFields) {
  // A field added to params.hpp or PackingParams must also go into params_json.cpp (reader and
  // to_json; every_parameter_key if written only when not the default), studies/schema/*.json
  // and, for SimulationParams in the default form, tests/golden/identity.py; otherwise two
  // different runs could share one id. These sizes (x86-64, g++ 12) catch that.
  EXPECT_EQ(sizeof(Material), 56u);
  EXPECT_EQ(sizeof(ModelOptions), 80u);
  EXPECT_EQ(sizeof(QuasiStaticOptions), 96u);
  EXPECT_EQ(sizeof(StopCriteria), 24u);
  EXPECT_EQ(sizeof(OutputOptions), 32u);
  EXPECT_EQ(sizeof(TemperatureSegment), 32u);
  EXPECT_EQ(sizeof(ExplicitOptions), 64u);
  EXPECT_EQ(sizeof(SimulationParams), 448u);
  EXPECT_EQ(sizeof(PackingParams), 208u);
}

// The early-sampling keys appear only when it is on, so that the params (and the run ids) of
// runs without it are those written before the option existed.
TEST(ParamsJson, EarlySamplingKeysAreWrittenOnlyWhenOn) {
  EXPECT_FALSE(to_json(SimulationParams{})["output"].contains("early_every_density"));
  const json in = json::parse(R"({"output": {"early_every_density": 1e-4, "early_window_density": 0.02}})");
  const SimulationParams p = simulation_params_from_json(in, "x");
  EXPECT_EQ(p.output.early_every_density, 1e-4);
  EXPECT_EQ(p.output.early_window_density, 0.02);
  const json out = to_json(p);
  EXPECT_EQ(out["output"]["early_every_density"], 1e-4);
  EXPECT_EQ(out["output"]["early_window_density"], 0.02);
  EXPECT_EQ(to_json(simulation_params_from_json(out, "x")), out);
  EXPECT_NO_THROW(detail::validate_against_schema(out, "params.schema.json", "early"));
}

// Options written into a run's parameters only when not the default (so that the ids of the
// runs without them stay): absent by default, read and written back, in the schema, and a wrong
// value refused.
TEST(ParamsJson, OptionalKeysAreWrittenOnlyWhenNotTheDefault) {
  struct Case {
    const char *section, *key, *value, *wrong;
    std::function<bool(const SimulationParams&)> is_set;
  } cases[] = {
      {"quasi_static", "start_rates", "predicted", "guessed",
       [](const SimulationParams& p) { return p.quasi_static.start_rates == StartRates::predicted; }},
      {"model", "table_extrapolation", "hold_force", "hold",
       [](const SimulationParams& p) { return p.model.table_extrapolation == TableExtrapolation::hold_force; }},
      {"quasi_static", "error_contacts", "all", "every",
       [](const SimulationParams& p) { return p.quasi_static.error_contacts == ErrorContacts::all; }},
      {"model", "branch_switch", "jump", "step",
       [](const SimulationParams& p) { return p.model.branch_switch == BranchSwitch::jump; }},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.key);
    EXPECT_FALSE(to_json(SimulationParams{})[c.section].contains(c.key));
    const SimulationParams p = simulation_params_from_json(json{{c.section, {{c.key, c.value}}}}, "x");
    EXPECT_TRUE(c.is_set(p));
    const json out = to_json(p);
    EXPECT_EQ(out[c.section][c.key], c.value);
    EXPECT_EQ(to_json(simulation_params_from_json(out, "x")), out);
    EXPECT_NO_THROW(detail::validate_against_schema(out, "params.schema.json", c.key));
    EXPECT_THROW(simulation_params_from_json(json{{c.section, {{c.key, c.wrong}}}}, "x"), InputError);
  }
}

// quasi_static.rotational_drag (model version 7): written only when not the default, read back
// exactly, a negative or non-number value refused by name.
TEST(ParamsJson, RotationalDragIsWrittenOnlyWhenNotTheDefault) {
  EXPECT_FALSE(to_json(SimulationParams{})["quasi_static"].contains("rotational_drag"));
  EXPECT_EQ(SimulationParams{}.quasi_static.rotational_drag, 1e-4);
  const SimulationParams p = simulation_params_from_json(json{{"quasi_static", {{"rotational_drag", 0}}}}, "x");
  EXPECT_EQ(p.quasi_static.rotational_drag, 0);
  const json out = to_json(p);
  EXPECT_EQ(out["quasi_static"]["rotational_drag"], 0);
  EXPECT_EQ(to_json(simulation_params_from_json(out, "x")), out);
  EXPECT_NO_THROW(detail::validate_against_schema(out, "params.schema.json", "rotational_drag"));
  for (const json& wrong : {json(-1e-4), json("small")}) {
    try {
      simulation_params_from_json(json{{"quasi_static", {{"rotational_drag", wrong}}}}, "x");
      ADD_FAILURE() << wrong;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("rotational_drag"), std::string::npos) << e.what();
    }
  }
}

TEST(ParamsJson, ResolvedFormsPassTheShippedSchema) {
  EXPECT_NO_THROW(detail::validate_against_schema(to_json(SimulationParams{}),
                                                  "params.schema.json", "defaults"));
  const json bad = json::parse(R"({"quasi_static": {"max_step_strain": 0.5}})");
  try {
    detail::validate_against_schema(bad, "params.schema.json", "bad.json");
    FAIL() << "schema accepted max_step_strain 0.5";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.json: /quasi_static/max_step_strain: expected"),
              std::string::npos)
        << e.what();
  }
}

// contact_eta: the schemas, the params reader and the packing generator accept the same range
// (the generator used to take [1, 1.5) while the others took [1, 1.2]).
TEST(ParamsJson, ContactEtaRangeIsTheSameEverywhere) {
  for (const char* schema : {"params.schema.json", "study.schema.json"}) {
    std::ifstream in(detail::schema_dir() + "/" + schema);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    int found = 0;
    // Every "contact_eta" property of the schema, wherever it is nested.
    std::function<void(const json&)> visit = [&](const json& j) {
      if (!j.is_structured()) return;
      if (j.is_object() && j.contains("contact_eta") && j["contact_eta"].is_object() &&
          j["contact_eta"].contains("maximum")) {
        EXPECT_EQ(j["contact_eta"]["minimum"].get<double>(), kMinContactEta) << schema;
        EXPECT_EQ(j["contact_eta"]["maximum"].get<double>(), kMaxContactEta) << schema;
        ++found;
      }
      for (const auto& v : j) visit(v);
    };
    visit(json::parse(text));
    EXPECT_GE(found, 1) << schema;
  }
  for (const double eta : {1.05, kMaxContactEta}) {  // 1 itself needs attraction_shell 0
    PackingParams p = packing_params_from_json(json{{"contact_eta", eta}}, "p.json");
    EXPECT_EQ(p.contact_eta, eta);
    EXPECT_NO_THROW(validate_packing_params(p)) << eta;
  }
  for (const double eta : {0.99, 1.2000001, 1.3}) {
    EXPECT_THROW(packing_params_from_json(json{{"contact_eta", eta}}, "p.json"), InputError) << eta;
    PackingParams p;
    p.contact_eta = eta;
    EXPECT_THROW(validate_packing_params(p), InputError) << eta;
  }
}
