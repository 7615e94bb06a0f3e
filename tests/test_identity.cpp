// Run identity: canonical JSON and SHA-256 ids pinned by tests/golden/identity.json, which
// tests/golden/identity.py computes independently from the stated policy.
#include <gtest/gtest.h>

#include <fstream>
#include <set>

#include "sinter/campaign/study.hpp"

using namespace sinter::campaign;
using nlohmann::json;

namespace {
json golden() {
  std::ifstream in(std::string(SINTER_TEST_DIR) + "/golden/identity.json");
  return json::parse(in);
}
}  // namespace

TEST(CanonicalJson, MatchesGoldenStringsAndHashes) {
  const json g = golden();  // a named copy: range-for does not extend a temporary's subobject
  for (const auto& c : g["cases"]) {
    EXPECT_EQ(canonical_json(c["json"]), c["canonical"].get<std::string>());
    EXPECT_EQ(sha256_hex(canonical_json(c["json"])), c["sha256"].get<std::string>());
  }
}

TEST(CanonicalJson, Sha256OfKnownVector) {
  // FIPS 180-2 test vector "abc".
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST(CanonicalJson, IndependentOfKeyOrderAndWhitespace) {
  const json a = json::parse(R"({"b": {"y": 2, "x": [1, 2]}, "a": "s"})");
  const json b = json::parse("{\n  \"a\" : \"s\",\n\t\"b\":{\"x\":[1,2],   \"y\":2}}");
  const auto oa = nlohmann::ordered_json::parse(R"({"b": {"y": 2, "x": [1, 2]}, "a": "s"})");
  EXPECT_EQ(canonical_json(a), canonical_json(b));
  EXPECT_EQ(canonical_json(a), canonical_json(json(oa)));
  EXPECT_EQ(canonical_json(a), R"({"a":"s","b":{"x":[1,2],"y":2}})");
}

TEST(CanonicalJson, OneAndOnePointZeroAreOneValue) {
  EXPECT_EQ(canonical_json(json::parse("[1, 1.0, 1e0, 10E-1]")), "[1,1,1,1]");
  EXPECT_EQ(run_identity(json::parse(R"({"x": 1})"), "p", "t", "1"),
            run_identity(json::parse(R"({"x": 1.0})"), "p", "t", "1"));
  EXPECT_NE(run_identity(json::parse(R"({"x": 1})"), "p", "t", "1"),
            run_identity(json::parse(R"({"x": 1.0000000000000002})"), "p", "t", "1"));
}

TEST(CanonicalJson, RefusesIntegersThatAreNotDoubles) {
  EXPECT_NO_THROW(canonical_json(json(9007199254740992LL)));  // 2^53: exact
  EXPECT_THROW(canonical_json(json(9007199254740993LL)), std::invalid_argument);
}

TEST(RunIdentity, MatchesGoldenIds) {
  const json g = golden();
  const json& p = g["packing"];
  EXPECT_EQ(packing_identity(p["params"], p["generator_version"]), p["id"].get<std::string>());
  const json& r = g["run"];
  EXPECT_EQ(run_identity(r["params"], r["packing_id"], r["tables_sha256"], r["model_version"]),
            r["id"].get<std::string>());
  const json& s = g["seed"];
  EXPECT_EQ(derive_seed(s["base_seed"], s["setup"], s["z0"], s["replicate"]),
            s["seed"].get<std::uint64_t>());
}

TEST(RunIdentity, DependsOnPackingTablesModelVersionAndEveryValueButThreads) {
  json params = to_json(sinter::SimulationParams{});
  const std::string id = run_identity(params, "pack", "t", "1");
  EXPECT_NE(id, run_identity(params, "pack2", "t", "1"));
  EXPECT_NE(id, run_identity(params, "pack", "t2", "1"));
  EXPECT_NE(id, run_identity(params, "pack", "t", "2"));
  json changed = params;
  changed["quasi_static"]["max_step_strain"] = 3e-4;
  EXPECT_NE(id, run_identity(changed, "pack", "t", "1"));
  json threads = params;
  threads["threads"] = 2;  // an execution setting: same run
  EXPECT_EQ(id, run_identity(threads, "pack", "t", "1"));
  json pk = to_json(sinter::PackingParams{});
  json pk_threads = pk;
  pk_threads["threads"] = 8;
  EXPECT_EQ(packing_identity(pk), packing_identity(pk_threads));
  pk["seed"] = 2;
  EXPECT_NE(packing_identity(pk), packing_identity(pk_threads));
}

TEST(RunIdentity, DerivedSeedsAreDistinctAndExactAsDoubles) {
  std::set<std::uint64_t> seeds;
  for (const char* setup : {"1", "2"})
    for (double z0 : {4.0, 5.0})
      for (long rep = 0; rep < 3; ++rep) {
        const std::uint64_t s = derive_seed(42, setup, z0, rep);
        EXPECT_LT(s, std::uint64_t(1) << 53);
        seeds.insert(s);
      }
  EXPECT_EQ(seeds.size(), 12u);
  EXPECT_EQ(derive_seed(42, "1", 4, 0), derive_seed(42, "1", 4.0, 0));
  EXPECT_NE(derive_seed(42, "1", 4, 0), derive_seed(43, "1", 4, 0));
}

TEST(PackingIdentity, FileIdIsTheDigestOfItsContentDigestAlone) {
  // Python (hashlib): sha256(b"abc"), then sha256 of '{"sha256":"<that>","source":"file"}'.
  const std::string abc = "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad";
  EXPECT_EQ(sha256_hex("abc"), abc);
  EXPECT_EQ(file_packing_identity(abc), "a5efb88a0f4081396b299cf88142ef82f926364e3b80d448d679380e36a0a588");
  EXPECT_NE(file_packing_identity(abc), file_packing_identity(sha256_hex("abd")));
}
