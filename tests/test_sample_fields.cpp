// One list of Sample's fields (sinter/sample_fields.hpp) drives every format: the list covers the
// struct, and the CSV, the result JSON, the store's sample table and `curves` view, and a
// checkpoint each carry every field of it, value for value (the store's values: test_store.cpp).
#include <gtest/gtest.h>

#include <cstddef>
#include <cstring>
#include <map>
#include <set>
#include <sstream>
#include <string>

#include "sinter/campaign/store.hpp"
#include "sinter/campaign/worker.hpp"
#include "sinter/sample_csv.hpp"
#include "sinter/sample_fields.hpp"
#include "sinter/simulation.hpp"
#include "support/lattices.hpp"
#include "test_campaign_util.hpp"

using namespace sinter;
using sinter::campaign::testing::TempDir;

namespace {

// A sample whose every field holds its own value (field k: k + 1, the histogram 100 + bin; the
// doubles with a fractional part so that a column read as an integer would not match).
Sample distinct_sample() {
  Sample s;
  int k = 0;
  for_each_sample_field([&](const auto& field) {
    auto& v = s.*field.member;
    ++k;
    if constexpr (std::decay_t<decltype(field)>::is_histogram) {
      for (std::size_t b = 0; b < v.size(); ++b) v[b] = static_cast<int>(100 + b);
    } else if constexpr (std::is_floating_point_v<std::decay_t<decltype(v)>>) {
      v = k + 0.25;
    } else {
      v = k;
    }
  });
  return s;
}

// Every field of a and b equal (exactly).
void expect_same_fields(const Sample& a, const Sample& b, const std::string& where) {
  for_each_sample_field([&](const auto& field) {
    EXPECT_TRUE(a.*field.member == b.*field.member) << where << ": field " << field.name;
  });
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream ss(line);
  for (std::string c; std::getline(ss, c, ',');) cells.push_back(c);
  return cells;
}

}  // namespace

TEST(SampleFields, ListNamesEveryMemberOfSampleOnce) {
  // The member count is checked at compile time (sample_fields.hpp); here: no member twice
  // (which, with the count equal, would leave another out), and no name twice.
  std::set<std::size_t> offsets;
  std::set<std::string> names;
  const Sample s;
  for_each_sample_field([&](const auto& field) {
    const auto offset = static_cast<std::size_t>(reinterpret_cast<const char*>(&(s.*field.member)) -
                                                 reinterpret_cast<const char*>(&s));
    EXPECT_TRUE(offsets.insert(offset).second) << field.name << " listed twice";
    EXPECT_TRUE(names.insert(field.name).second) << field.name;
  });
  EXPECT_EQ(offsets.size(), kSampleFieldCount);
}

TEST(SampleFields, CsvHasAColumnWithTheValueOfEveryField) {
  const Sample s = distinct_sample();
  std::ostringstream out;
  write_samples_csv_header(out);
  write_sample_csv_row(out, s);
  std::istringstream in(out.str());
  std::string header, row;
  std::getline(in, header);
  std::getline(in, row);
  const auto names = split(header), cells = split(row);
  ASSERT_EQ(names.size(), cells.size());
  std::map<std::string, std::string> cell;
  for (std::size_t c = 0; c < names.size(); ++c) cell[names[c]] = cells[c];
  EXPECT_EQ(names.size(), kSampleFieldCount - 1 + kZHistogramBins);
  for_each_sample_field([&](const auto& field) {
    const auto& v = s.*field.member;
    if constexpr (std::decay_t<decltype(field)>::is_histogram) {
      for (int b = 0; b < kZHistogramBins; ++b) {
        const std::string col = "z" + std::to_string(b) + (b + 1 == kZHistogramBins ? "plus" : "");
        ASSERT_TRUE(cell.count(col)) << col;
        EXPECT_EQ(std::stoi(cell[col]), v[b]) << col;
      }
    } else {
      ASSERT_TRUE(cell.count(field.name)) << field.name << " missing from the CSV";
      EXPECT_EQ(std::stod(cell[field.name]), static_cast<double>(v)) << field.name;  // exact: k + 0.25
    }
  });
}

TEST(SampleFields, ResultJsonCarriesEveryFieldAndReadsBackExactly) {
  const Sample s = distinct_sample();
  const nlohmann::json j = campaign::to_json(s);
  for_each_sample_field([&](const auto& field) { EXPECT_TRUE(j.contains(field.name)) << field.name; });
  EXPECT_EQ(j.size(), kSampleFieldCount);
  expect_same_fields(campaign::sample_from_json(nlohmann::json::parse(j.dump())), s, "JSON");
}

TEST(SampleFields, StoreTableAndCurvesViewHaveAColumnForEveryField) {
  TempDir t("sample_fields");
  campaign::Db db = campaign::Db::open(t.file("a.db"), campaign::OpenMode::read_write);
  for (const char* rel : {"sample", "curves"}) {
    std::set<std::string> cols;
    auto st = db.prepare(std::string("SELECT name FROM pragma_table_info('") + rel + "')");
    while (st.step()) cols.insert(st.text(0));
    for_each_sample_field([&](const auto& field) {
      EXPECT_TRUE(cols.count(field.name)) << field.name << " missing from " << rel;
    });
    EXPECT_EQ(cols.size(), kSampleFieldCount + 2) << rel;  // + run_id, seq
  }
}

TEST(SampleFields, CheckpointRestoresEveryFieldOfEverySample) {
  SimulationParams p;
  p.scheme = "explicit";  // inertia_ratio is non-zero only there
  p.stop.density = 0;
  p.stop.steps = 6;
  p.output.every_time_s = 1e-9;  // a sample every step
  Simulation sim(test::jittered_sc_lattice(4, 75e-9, 1.99, 0.004, 3), p);
  sim.run({});
  TempDir t("sample_fields");
  sim.save_checkpoint(t.file("c.ckpt"));
  const Simulation back = Simulation::restore(t.file("c.ckpt"), p);
  ASSERT_EQ(back.samples().size(), sim.samples().size());
  ASSERT_GE(sim.samples().size(), 2u);
  EXPECT_GT(sim.samples().back().inertia_ratio, 0);
  EXPECT_GT(sim.samples().back().background_drag_N_s_m, 0);
  for (std::size_t k = 0; k < sim.samples().size(); ++k)
    expect_same_fields(back.samples()[k], sim.samples()[k], "sample " + std::to_string(k));
}
