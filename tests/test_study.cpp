// Studies: the shipped files expand as documented; expansion rules (zip, exclude, replicates,
// overrides) give the expected counts; bad studies fail with file, JSON Pointer and expectation.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <unistd.h>

#include "sinter/campaign/study.hpp"
#include "support/temp_dir.hpp"

using namespace sinter;
using namespace sinter::campaign;
using nlohmann::json;
using ojson = nlohmann::ordered_json;  // study documents keep their key (axis) order

namespace {

const std::string kStudies = std::string(SINTER_TEST_DIR) + "/../studies/";

// A small valid study; tests patch it.
ojson mini() {
  return ojson::parse(R"({
    "name": "t", "seed": 3,
    "setups": {"a": {"n_particles": 100, "distribution": "mono", "density": 0.556},
               "b": {"n_particles": 100, "distribution": "lognormal", "density": 0.6,
                     "sigma_ln": 0.3}},
    "axes": {"setup": ["a", "b"], "z0": [4, 6], "variant": ["variable_z", "constant_z8"]},
    "base": {"stop": {"density": 0.8}}})");
}

Study load(const ojson& doc) { return load_study_text(doc.dump(2), "mini.json"); }

std::string error_of(const std::string& text) {
  try {
    load_study_text(text, "mini.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
std::string error_of(const ojson& doc) { return error_of(doc.dump(2)); }

std::set<std::string> run_ids(const Study& s) {
  std::set<std::string> ids;
  for (const auto& r : s.runs) ids.insert(r.id);
  return ids;
}

}  // namespace

TEST(Study, ShippedStudiesExpandToTheDocumentedCounts) {
  struct Expect {
    const char* file;
    std::size_t runs, packings;
  } cases[] = {{"ci-mini.json", 16, 8},
               {"paper.json", 72, 36},
               {"paper-early.json", 18, 18},
               {"paper-small.json", 24, 12},
               {"examples/step-size-convergence.json", 40, 8},
               {"extrapolation.json", 96, 24}};
  for (const auto& c : cases) {
    const Study s = load_study(kStudies + c.file);
    EXPECT_EQ(s.runs.size(), c.runs) << c.file;
    EXPECT_EQ(s.packings.size(), c.packings) << c.file;
    EXPECT_EQ(run_ids(s).size(), c.runs) << c.file;
    EXPECT_EQ(s.file_sha256.size(), 64u);
    EXPECT_EQ(s.path, kStudies + c.file);
  }
}

TEST(Study, PaperStudyResolvesThePaperSetups) {
  const Study s = load_study(kStudies + "paper.json");
  const long n[] = {49000, 33000, 56000, 38000};
  const double rho[] = {0.556, 0.565, 0.630, 0.631};
  for (const auto& r : s.runs) {
    const int k = std::stoi(r.axes["setup"].get<std::string>()) - 1;
    const PackingParams p = packing_params_from_json(r.packing.params, "x");
    EXPECT_EQ(p.n_particles, n[k]);
    EXPECT_EQ(p.density, rho[k]);
    EXPECT_EQ(p.target_z, r.axes["z0"].get<double>());
    EXPECT_EQ(p.median_radius_m, 75e-9);  // 75 nm / 1e9 is the nearest double to 75e-9
    EXPECT_EQ(p.distribution, k % 2 ? SizeDistribution::lognormal : SizeDistribution::mono);
    const SimulationParams q = simulation_params_from_json(r.params, "x");
    EXPECT_EQ(q.model.variant == ModelVariant::constant_z8,
              r.axes["variant"].get<std::string>() == "constant_z8");
    EXPECT_EQ(q.stop.density, 0.90);
    EXPECT_EQ(r.params["temperature"], json::parse(R"({"start_C": 1150, "segments":
        [{"ramp_K_per_min": 25, "to_C": 1350}, {"hold_s": 0}]})"));
  }
}

TEST(Study, VariantsOfOneSampleShareOnePacking) {
  const Study s = load(mini());
  ASSERT_EQ(s.runs.size(), 8u);
  EXPECT_EQ(s.packings.size(), 4u);
  // Axis order: setup outermost, variant innermost.
  EXPECT_EQ(s.runs[0].packing.id, s.runs[1].packing.id);
  EXPECT_NE(s.runs[0].id, s.runs[1].id);
  EXPECT_NE(s.runs[0].packing.id, s.runs[2].packing.id);
  EXPECT_EQ(s.axis_names, (std::vector<std::string>{"setup", "z0", "variant"}));
}

TEST(Study, IdsIgnoreKeyOrderWhitespaceAndNumberSpelling) {
  const Study a = load(mini());
  const std::string respelled = R"({"base":{"stop":{"density":0.80}},
     "axes": {"setup": ["a", "b"], "z0": [4.0, 6e0], "variant": ["variable_z", "constant_z8"]},
     "setups": {"b": {"sigma_ln": 0.30, "density": 0.6, "distribution": "lognormal",
                      "n_particles": 1e2},
                "a": {"density": 0.556, "n_particles": 100, "distribution": "mono"}},
     "seed": 3, "name": "t"})";
  const Study b = load_study_text(respelled, "other.json");
  EXPECT_EQ(run_ids(a), run_ids(b));
}

TEST(Study, AddingAnAxisValueAddsExactlyTheNewRuns) {
  const Study before = load(mini());
  ojson more = mini();
  more["axes"]["z0"].push_back(5);
  const Study after = load(more);
  EXPECT_EQ(after.runs.size(), 12u);
  const auto old_ids = run_ids(before), new_ids = run_ids(after);
  EXPECT_TRUE(std::includes(new_ids.begin(), new_ids.end(), old_ids.begin(), old_ids.end()));
  // ... and so does a new generic axis whose first value is the default.
  ojson axis = mini();
  axis["axes"]["quasi_static.max_step_strain"] = {sinter::QuasiStaticOptions{}.max_step_strain, 3e-4};
  const auto axis_ids = run_ids(load(axis));
  EXPECT_EQ(axis_ids.size(), 16u);
  EXPECT_TRUE(std::includes(axis_ids.begin(), axis_ids.end(), old_ids.begin(), old_ids.end()));
  // ... and so do more replicates (replicate 0 keeps its seed).
  ojson reps = mini();
  reps["replicates"] = 2;
  const auto rep_ids = run_ids(load(reps));
  EXPECT_EQ(rep_ids.size(), 16u);
  EXPECT_TRUE(std::includes(rep_ids.begin(), rep_ids.end(), old_ids.begin(), old_ids.end()));
}

TEST(Study, ZipExcludeReplicatesAndOverridesCount) {
  ojson doc = mini();
  doc["axes"]["quasi_static.max_step_strain"] = {1e-3, 3e-4, 1e-4};
  doc["axes"]["quasi_static.max_dT_per_step_K"] = {2, 1, 0.5};
  doc["zip"] = ojson::array(
      {ojson::array({"quasi_static.max_step_strain", "quasi_static.max_dT_per_step_K"})});
  EXPECT_EQ(load(doc).runs.size(), 2u * 2 * 2 * 3);  // zip: 3 pairs, not 9

  doc["exclude"] = ojson::parse(R"([{"setup": "b", "z0": 4}])");
  EXPECT_EQ(load(doc).runs.size(), 3u * 2 * 3);  // one of four (setup, z0) pairs gone

  doc["replicates"] = 3;
  const Study rep = load(doc);
  EXPECT_EQ(rep.runs.size(), 3u * 3 * 2 * 3);
  EXPECT_EQ(rep.packings.size(), 3u * 3);  // replicates are new samples
  EXPECT_EQ(rep.axis_names.back(), "replicate");

  doc["overrides"] = ojson::parse(
      R"([{"when": {"setup": "a"}, "set": {"stop": {"time_s": 100}}},
          {"when": {"setup": "a", "replicate": 1}, "set": {"stop": {"time_s": 200}}}])");
  const Study ov = load(doc);
  ASSERT_EQ(ov.runs.size(), rep.runs.size());
  std::map<double, int> times;
  for (const auto& r : ov.runs) ++times[r.params["stop"]["time_s"].get<double>()];
  EXPECT_EQ(times[0], 1 * 3 * 2 * 3);      // setup b, z0 6 only
  EXPECT_EQ(times[100], 2 * 2 * 2 * 3);    // setup a, replicates 0 and 2
  EXPECT_EQ(times[200], 2 * 1 * 2 * 3);    // later overrides win
}

TEST(Study, PlanTableHasARowPerRunAndAColumnPerAxis) {
  const Study s = load(mini());
  const std::string table = format_plan_table(s);
  std::vector<std::string> lines;
  std::stringstream ss(table);
  for (std::string l; std::getline(ss, l);) lines.push_back(l);
  ASSERT_EQ(lines.size(), 1 + s.runs.size() + 1);  // header, rows, summary
  for (const char* col : {"setup", "z0", "variant", "run", "packing"})
    EXPECT_NE(lines[0].find(col), std::string::npos);
  EXPECT_NE(lines[1].find(short_id(s.runs[0].id)), std::string::npos);
  EXPECT_NE(lines[1].find(short_id(s.runs[0].packing.id)), std::string::npos);
  EXPECT_NE(lines[2].find("constant_z8"), std::string::npos);
  EXPECT_EQ(lines.back(), "8 runs on 4 packings (study t)");
}

TEST(StudyErrors, MalformedJsonGivesFileLineAndColumn) {
  const sinter::test::TempDir dir("study");
  const std::string path = dir.file("broken.json");
  std::ofstream(path) << "{\n  \"name\": \"t\",\n  \"axes\": {\"z0\": [4,]}\n}\n";
  std::string msg;
  try {
    load_study(path);
  } catch (const InputError& e) {
    msg = e.what();
  }
  EXPECT_NE(msg.find(path + ": malformed JSON"), std::string::npos) << msg;
  EXPECT_NE(msg.find("line 3, column 21"), std::string::npos) << msg;
}

TEST(StudyErrors, EachClassOfBadInputNamesFileAndPointer) {
  struct Case {
    const char* what;
    ojson doc;
    std::vector<std::string> parts;
  };
  auto patched = [](auto&& f) {
    ojson d = mini();
    f(d);
    return d;
  };
  const std::vector<Case> cases = {
      {"unknown key at depth", patched([](ojson& d) { d["base"]["quasi_static"]["cg_tol"] = 1; }),
       {"mini.json: /base/quasi_static/cg_tol: expected one of the keys", "unknown key \"cg_tol\""}},
      {"unknown top-level key", patched([](ojson& d) { d["axis"] = json::object(); }),
       {"mini.json: /axis: expected one of the keys", "unknown key \"axis\""}},
      {"wrong type", patched([](ojson& d) { d["base"]["stop"]["density"] = "0.8"; }),
       {"mini.json: /base/stop/density: expected", "got the string \"0.8\""}},
      {"out of range", patched([](ojson& d) { d["base"]["material"]["dihedral_psi_deg"] = 120; }),
       {"mini.json: /base/material/dihedral_psi_deg: expected", "got the number 120"}},
      {"impossible z0", patched([](ojson& d) { d["axes"]["z0"] = {4, -1}; }),
       {"mini.json: /axes/z0/1: expected", "got the number -1"}},
      {"z0 above 12", patched([](ojson& d) { d["axes"]["z0"] = ojson::array({13}); }),
       {"mini.json: /axes/z0/0: expected", "got the number 13"}},
      {"setup density", patched([](ojson& d) { d["setups"]["a"]["density"] = 0.8; }),
       {"mini.json: /setups/a/density: expected", "got the number 0.8"}},
      {"sigma for mono", patched([](ojson& d) { d["setups"]["a"]["sigma_ln"] = 0.3; }),
       {"mini.json: /setups/a/sigma_ln: expected no sigma_ln for a mono-sized setup"}},
      {"bad zip", patched([](ojson& d) {
         d["axes"]["quasi_static.max_step_strain"] = {1e-3, 3e-4};
         d["zip"] = ojson::array({ojson::array({"z0", "quasi_static.max_step_strain", "variant"})});
         d["axes"]["z0"] = {4, 5, 6};
       }),
       {"mini.json: /zip/0: expected axes of one length", "z0 has 3 values",
        "\"quasi_static.max_step_strain\" with 2"}},
      {"zip of unknown axis", patched([](ojson& d) { d["zip"] = ojson::array({ojson::array({"z0", "zz"})}); }),
       {"mini.json: /zip/0/1: expected the name of an axis (setup, z0, variant)", "\"zz\""}},
      {"exclusion of unknown axis", patched([](ojson& d) { d["exclude"] = ojson::parse(R"([{"Z0": 4}])"); }),
       {"mini.json: /exclude/0/Z0: expected the name of an axis"}},
      {"exclusion of unknown value", patched([](ojson& d) { d["exclude"] = ojson::parse(R"([{"z0": 5}])"); }),
       {"mini.json: /exclude/0/z0: expected one of the values of axis z0 (4, 6)",
        "got the number 5"}},
      {"override of unknown value",
       patched([](ojson& d) {
         d["overrides"] = ojson::parse(R"([{"when": {"setup": "c"}, "set": {}}])");
       }),
       {"mini.json: /overrides/0/when/setup: expected one of the values of axis setup"}},
      {"override sets a bad value",
       patched([](ojson& d) {
         d["overrides"] = ojson::parse(R"([{"when": {"setup": "a"}, "set": {"threads": -2}}])");
       }),
       {"mini.json: /overrides/0/set/threads: expected"}},
      {"duplicate axis values", patched([](ojson& d) { d["axes"]["z0"] = {4, 6, 4.0}; }),
       {"mini.json: /axes/z0/2: expected each value once"}},
      {"unknown setup", patched([](ojson& d) { d["axes"]["setup"] = {"a", "c"}; }),
       {"mini.json: /axes/setup/1: expected the name of a setup (\"a\", \"b\")"}},
      {"unknown axis path", patched([](ojson& d) { d["axes"]["quasi_static.step"] = {1}; }),
       {"mini.json: /axes/quasi_static.step: expected an axis", "no parameter \"step\""}},
      {"bad generic axis value",
       patched([](ojson& d) { d["axes"]["quasi_static.max_step_strain"] = {1e-3, 0.5}; }),
       {"mini.json: /axes/quasi_static.max_step_strain/1: expected a number in (0, 0.1]"}},
      {"two axes, one parameter", patched([](ojson& d) { d["axes"]["model.variant"] = ojson::array({"variable_z"}); }),
       {"mini.json: /axes/model.variant: expected an axis of its own parameter, not one that axis "
        "\"variant\" sets"}},
      {"threads axis", patched([](ojson& d) { d["axes"]["threads"] = {1, 2}; }),
       {"mini.json: /axes/threads: expected an axis that changes what a run computes"}},
      {"empty expansion", patched([](ojson& d) { d["exclude"] = ojson::parse(R"([{"z0": 4}, {"z0": 6}])"); }),
       {"mini.json: /exclude: expected a study with at least one run"}},
      {"overrides collapse an axis",
       patched([](ojson& d) {
         d["axes"]["quasi_static.integrator"] = {"euler", "heun"};
         d["overrides"] = ojson::parse(
             R"([{"when": {"setup": "a"}, "set": {"quasi_static": {"integrator": "euler"}}}])");
       }),
       {"mini.json: /axes: expected runs with distinct parameters"}},
      {"stop below green density", patched([](ojson& d) { d["base"]["stop"]["density"] = 0.58; }),
       {"mini.json: run {\"setup\":\"b\",\"variant\":\"variable_z\",\"z0\":4}: /stop/density",
        "green density 0.6 of setup b"}},
      {"schema: missing z0 axis", patched([](ojson& d) { d["axes"].erase("z0"); }),
       {"mini.json: /axes: expected the required key \"z0\", got an object without it"}},
      {"unshipped dihedral angle",
       patched([](ojson& d) { d["base"]["material"]["dihedral_psi_deg"] = 50; }),
       {"/material/dihedral_psi_deg (resolved parameters)",
        "material.dihedral_psi_deg = 50: no equilibrium-surface table ships", "(shipped: 45, 60, 75 degrees"}},
      {"unreadable table", patched([](ojson& d) { d["base"]["model"]["table_path"] = "/nonexistent.csv"; }),
       {"/model/table_path (resolved parameters)", "cannot read the equilibrium-surface table"}},
      {"schema: bad name", patched([](ojson& d) { d["name"] = "a b"; }),
       {"mini.json: /name: expected what study.schema.json allows"}},
  };
  for (const auto& c : cases) {
    const std::string msg = error_of(c.doc);
    ASSERT_FALSE(msg.empty()) << c.what;
    for (const auto& part : c.parts)
      EXPECT_NE(msg.find(part), std::string::npos) << c.what << "\n -> " << msg;
  }
}

// Keys written only when not the default (start_rates, table_extrapolation, early sampling) are
// still run parameters an axis may sweep; the default's runs keep the ids of a study without it.
TEST(Study, AxesOverKeysWrittenOnlyWhenNotTheDefault) {
  const std::set<std::string> plain = run_ids(load(mini()));
  ojson doc = mini();
  doc["axes"]["model.table_extrapolation"] = ojson::array({"linear", "hold_force"});
  doc["axes"]["quasi_static.start_rates"] = ojson::array({"solved", "predicted"});
  const Study s = load(doc);
  ASSERT_EQ(s.runs.size(), 4 * plain.size());
  std::size_t shared = 0;
  for (const auto& r : s.runs) shared += plain.count(r.id);
  EXPECT_EQ(shared, plain.size());  // linear + solved: the runs of the study without the axes
  doc["axes"]["model.table_extrapolation"] = ojson::array({"linear", "held"});
  EXPECT_THROW(load(doc), InputError);
}

TEST(Study, ShippedDihedralAnglesPlanAsDistinctRuns) {
  // 45 and 75 degrees ship (solver/data/psi45.csv, psi75.csv): a study at each plans, and no run
  // id coincides with one of the 60-degree study or of the other angle.
  std::set<std::string> seen = run_ids(load(mini()));
  const std::size_t per_study = seen.size();
  for (double psi : {45.0, 75.0}) {
    ojson doc = mini();
    doc["base"]["material"]["dihedral_psi_deg"] = psi;
    const Study s = load(doc);
    ASSERT_EQ(s.runs.size(), per_study) << psi;
    for (const auto& r : s.runs) EXPECT_TRUE(seen.insert(r.id).second) << psi << ": " << r.id;
  }
}

TEST(Study, TableContentIsPartOfTheRunIdentity) {
  // Same parameters, same table path; one digit of the table changed: every run is new.
  const sinter::test::TempDir tmp("table");
  const std::string path = tmp.file("sinter_table_identity.csv");
  std::ifstream in(std::string(SINTER_DATA_DIR) + "/psi60.csv");
  std::stringstream table;
  table << in.rdbuf();
  std::ofstream(path) << table.str();
  ojson doc = mini();
  doc["base"]["model"]["table_path"] = path;
  const auto before = run_ids(load(doc));
  std::string edited = table.str();
  const auto at = edited.find("0.42453");  // sc, s = 2.00: X
  ASSERT_NE(at, std::string::npos);
  edited.replace(at, 7, "0.42454");
  std::ofstream(path) << edited;
  const auto after = run_ids(load(doc));
  EXPECT_EQ(before.size(), after.size());
  for (const auto& id : after) EXPECT_EQ(before.count(id), 0u);
  std::filesystem::remove(path);
}

TEST(StudyErrors, DuplicateKeysAreRejectedWithTheirPointer) {
  const std::string text = R"({"name": "t", "setups": {"a": {"n_particles": 10, "density": 0.5}},
    "axes": {"z0": [4], "z0": [6]}})";
  const std::string msg = error_of(text);
  EXPECT_NE(msg.find("mini.json: /axes/z0: expected each key once in an object"),
            std::string::npos)
      << msg;
}

TEST(StudyErrors, SchemaDirectoryCanBeOverriddenAndMustExist) {
  ::setenv("SINTER_SCHEMA_DIR", "/nonexistent-sinter-schemas", 1);
  const std::string msg = error_of(mini());
  ::unsetenv("SINTER_SCHEMA_DIR");
  EXPECT_NE(msg.find("/nonexistent-sinter-schemas/study.schema.json"), std::string::npos) << msg;
  EXPECT_EQ(error_of(mini()), "");
}

TEST(StudyErrors, ParamsFilesAreParsedStrictly) {
  const sinter::test::TempDir dir("params");
  const std::string path = dir.file("p.json");
  std::ofstream(path) << R"({"stop": {"density": 0.8, "density": 0.85}})";
  std::string msg;
  try {
    parse_json_file(path);
  } catch (const InputError& e) {
    msg = e.what();
  }
  std::ofstream(path) << R"({"stop": {"density": 0.85}})";
  EXPECT_EQ(simulation_params_from_json(parse_json_file(path), path).stop.density, 0.85);
  EXPECT_NE(msg.find(path + ": /stop/density: expected each key once"), std::string::npos) << msg;
}

TEST(StudyErrors, MissingFileIsNamed) {
  try {
    load_study("/nonexistent/x.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/x.json"), std::string::npos);
  }
}

// Found by fuzz_params: a number beyond double escaped as nlohmann's out_of_range, a message
// without the file. Now it is malformed JSON of that file, like any other.
TEST(StudyErrors, NumberBeyondDoubleIsMalformedJsonOfTheFile) {
  std::string msg;
  try {
    load_study_text(R"({"name": "x", "seed": 1.1E666})", "big.json");
  } catch (const InputError& e) {
    msg = e.what();
  }
  EXPECT_EQ(msg, "big.json: malformed JSON: number overflow parsing '1.1E666'");
}

// Setups read from a packing file (issue 12 item 5).
namespace {

// A simple cubic lattice of touching spheres: a valid packing, made in microseconds.
Configuration lattice(int side, double radius_m) {
  Configuration c;
  const double a = 2 * radius_m;
  c.box_m = side * a;
  for (int i = 0; i < side; ++i)
    for (int j = 0; j < side; ++j)
      for (int k = 0; k < side; ++k) {
        c.position_m.push_back(Vec3((i + 0.5) * a, (j + 0.5) * a, (k + 0.5) * a));
        c.radius_m.push_back(radius_m);
      }
  return c;
}

std::string file_sha256(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream b;
  b << in.rdbuf();
  return sha256_hex(b.str());
}

// mini() with setup "f" read from `path` (digest `sha`, or none when empty) beside "a".
ojson with_file_setup(const std::string& path, const std::string& sha) {
  ojson d = mini();
  d["setups"]["f"] = ojson::object();
  d["setups"]["f"]["file"] = path;
  if (!sha.empty()) d["setups"]["f"]["sha256"] = sha;
  d["axes"]["setup"] = {"a", "f"};
  return d;
}

}  // namespace

TEST(StudyFromFile, FileSetupIsIdentifiedByItsBytesAndNotCrossedWithZ0) {
  const sinter::test::TempDir tmp("file");
  const std::string xyz = tmp.file("p.xyz"), copy = tmp.file("copy.xyz"), sinp = tmp.file("p.sinp");
  write_configuration(lattice(5, 75e-9), xyz);
  write_configuration(lattice(5, 75e-9), sinp);
  std::filesystem::copy_file(xyz, copy);
  const std::string sha = file_sha256(xyz);
  const Study s = load(with_file_setup(xyz, sha));
  // Setup a: 2 z0 x 2 variants; setup f: the 2 variants once, without z0.
  ASSERT_EQ(s.runs.size(), 6u);
  ASSERT_EQ(s.packings.size(), 3u);
  std::set<std::string> file_runs;
  for (const auto& r : s.runs) {
    if (r.axes["setup"] != "f") continue;
    EXPECT_FALSE(r.axes.contains("z0")) << r.axes.dump();
    EXPECT_EQ(r.packing.id, file_packing_identity(sha));
    EXPECT_EQ(r.packing.params["file"], xyz);
    EXPECT_EQ(r.packing.params["sha256"], sha);
    EXPECT_EQ(r.packing.params["n_particles"], 125);
    file_runs.insert(r.id);
  }
  EXPECT_EQ(file_runs.size(), 2u);
  // The same bytes elsewhere are the same packing and runs; other bytes (the .sinp of the same
  // spheres) are another packing, so every run on it is new.
  auto ids_of = [](const Study& st) {
    std::set<std::string> ids;
    for (const auto& r : st.runs)
      if (r.axes["setup"] == "f") ids.insert(r.id);
    return ids;
  };
  EXPECT_EQ(ids_of(load(with_file_setup(copy, sha))), file_runs);
  const auto other = ids_of(load(with_file_setup(sinp, file_sha256(sinp))));
  EXPECT_EQ(other.size(), 2u);
  for (const auto& id : other) EXPECT_EQ(file_runs.count(id), 0u);
  EXPECT_NE(file_packing_identity(sha), file_packing_identity(file_sha256(sinp)));
}

TEST(StudyFromFile, RelativePathIsTakenFromTheStudyFilesDirectory) {
  const sinter::test::TempDir tmp("relfile");
  std::filesystem::create_directories(tmp.path / "packings");
  const std::string p = (tmp.path / "packings" / "p.xyz").string();
  write_configuration(lattice(5, 75e-9), p);
  const std::string study = tmp.file("s.json");
  std::ofstream(study) << with_file_setup("packings/p.xyz", file_sha256(p)).dump(2);
  const Study s = load_study(study);  // the test's working directory is elsewhere
  bool seen = false;
  for (const auto& r : s.runs)
    if (r.axes["setup"] == "f") {
      EXPECT_EQ(r.packing.params["file"], p);
      seen = true;
    }
  EXPECT_TRUE(seen);
}

TEST(StudyFromFile, StopDensityIsCheckedAgainstTheFilesDensity) {
  const sinter::test::TempDir tmp("filestop");
  const std::string xyz = tmp.file("p.xyz");
  write_configuration(lattice(5, 75e-9), xyz);  // density pi/6 = 0.5236
  ojson d = with_file_setup(xyz, file_sha256(xyz));
  d["axes"]["setup"] = {"f"};
  d["base"]["stop"]["density"] = 0.52;
  const std::string msg = error_of(d);
  EXPECT_NE(msg.find("/stop/density"), std::string::npos) << msg;
  EXPECT_NE(msg.find("green density 0.5235987755982"), std::string::npos) << msg;
}

TEST(StudyFromFile, MissingUnreadableChangedOrUnpinnedFilesNameTheFileAndTheProblem) {
  const sinter::test::TempDir tmp("badfile");
  const std::string xyz = tmp.file("p.xyz"), junk = tmp.file("junk.xyz"), missing = tmp.file("none.xyz");
  write_configuration(lattice(5, 75e-9), xyz);
  std::ofstream(junk) << "not a packing\n";
  const std::string sha = file_sha256(xyz);
  std::string edited;
  {
    std::ifstream in(xyz);
    std::ostringstream b;
    b << in.rdbuf();
    edited = b.str();
  }
  const auto at = edited.find_last_of("123456789");
  ASSERT_NE(at, std::string::npos);
  edited[at] = edited[at] == '1' ? '2' : '1';  // one digit of the last particle
  const std::string changed = tmp.file("changed.xyz");
  std::ofstream(changed) << edited;
  struct Case {
    const char* what;
    ojson doc;
    std::vector<std::string> parts;
  } cases[] = {
      {"missing", with_file_setup(missing, sha), {"mini.json: /setups/f/file: ", missing, "cannot open for reading"}},
      {"not a packing", with_file_setup(junk, file_sha256(junk)), {"/setups/f/file: ", junk}},
      {"changed", with_file_setup(changed, sha),
       {"/setups/f/file: ", changed, "changed since the study was planned", file_sha256(changed), sha}},
      {"no digest", with_file_setup(xyz, ""), {"mini.json: /setups/f: expected \"sha256\"", sha}},
      {"bad digest", with_file_setup(xyz, "abc"), {"mini.json: /setups/f/sha256: expected what study.schema.json allows"}},
      {"generator keys too", [&] {
         ojson d = with_file_setup(xyz, sha);
         d["setups"]["f"]["density"] = 0.5;
         return d;
       }(), {"/setups/f/density", "unknown key"}},
      {"neither", [&] {
         ojson d = mini();
         d["setups"]["a"].erase("n_particles");
         return d;
       }(), {"mini.json: /setups/a: expected the required key \"n_particles\" (or \"file\" and \"sha256\""}},
  };
  const auto before = std::distance(std::filesystem::directory_iterator(tmp.path), {});
  for (const auto& c : cases) {
    const std::string msg = error_of(c.doc);
    ASSERT_FALSE(msg.empty()) << c.what;
    for (const auto& part : c.parts)
      EXPECT_NE(msg.find(part), std::string::npos) << c.what << ": " << part << "\n -> " << msg;
  }
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(tmp.path), {}), before);  // nothing written
}
