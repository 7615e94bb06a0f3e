// The CI mini-campaign (studies/ci-mini.json: the paper's 4 setups scaled down, Z0 4 and 6, both
// variants) end to end: every run done, integrity ok, curves and summaries present, the db
// readable by the plain `sqlite3` client, a second `campaign run` starts nothing.
#include <cstdio>
#include <string>

#include "sinter/campaign/store.hpp"
#include "test_campaign_util.hpp"

using namespace sinter::campaign;
using namespace sinter::campaign::testing;

namespace {
std::string sqlite3_cli(const std::string& db, const std::string& sql) {
  std::string cmd = "sqlite3 -readonly '" + db + "' \"" + sql + "\" 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  char buf[512];
  while (p && fgets(buf, sizeof buf, p)) out += buf;
  if (p) pclose(p);
  while (!out.empty() && out.back() == '\n') out.pop_back();
  return out;
}
}  // namespace

TEST(CiMiniCampaign, RunsEndToEnd) {
  TempDir t("ci-mini");
  const std::string study = std::string(SINTER_TEST_DIR) + "/../studies/ci-mini.json";
  const std::string db = t.file("ci-mini.db");
  auto r = run_sinter({"campaign", "run", study, "--db", db}, t.path, 1200);
  ASSERT_EQ(r.exit_code, 0) << r.err;

  Store store(Db::open(db, OpenMode::read_only));
  const long runs = scalar(store.db(), "SELECT count(*) FROM runs WHERE study = 'ci-mini'");
  EXPECT_EQ(runs, 16);  // 4 setups x Z0 {4, 6} x 2 variants
  expect_campaign_complete(db, t.path / "ci-mini.work", runs);
  // Each run has a curve from t = 0 and a summary; the stop criterion (density 0.75, one hour
  // or 20,000 steps) was the reason it ended.
  EXPECT_EQ(scalar(store.db(), "SELECT count(DISTINCT run_id) FROM curves WHERE seq = 0 AND t_s = 0"), runs);
  EXPECT_EQ(scalar(store.db(), "SELECT count(*) FROM summaries WHERE stop_reason IN "
                               "('density','time','steps') AND failure_class IS NULL"), runs);
  // The out-of-range classes came through the child's JSON: each run's six add up to its total.
  EXPECT_EQ(scalar(store.db(), "SELECT count(*) FROM summaries WHERE oor_held + oor_no_lattice + oor_below_sc + oor_below_bcc + "
                               "oor_above + oor_other = round(out_of_range_fraction * law_evaluations)"), runs);
  EXPECT_GT(scalar(store.db(), "SELECT sum(oor_below_bcc) FROM summaries"), 0);
  EXPECT_EQ(scalar(store.db(), "SELECT count(*) FROM provenance WHERE git_describe IS NOT NULL "
                               "AND peak_rss_kb > 0 AND seed IS NOT NULL"), runs);

  // The plain sqlite3 client reads the documented views.
  EXPECT_EQ(sqlite3_cli(db, "SELECT count(*) FROM runs WHERE status = 'done'"), std::to_string(runs));
  EXPECT_EQ(sqlite3_cli(db, "PRAGMA integrity_check"), "ok");
  EXPECT_EQ(sqlite3_cli(db, "SELECT count(*) FROM summaries s JOIN runs r USING (run_id) "
                            "WHERE r.setup IS NOT NULL AND r.z0 IS NOT NULL AND r.variant IS NOT NULL"),
            std::to_string(runs));

  auto v = run_sinter({"campaign", "verify", "--db", db}, t.path);
  EXPECT_EQ(v.exit_code, 0) << v.out << v.err;
  auto again = run_sinter({"campaign", "run", study, "--db", db}, t.path);
  EXPECT_EQ(again.exit_code, 0) << again.err;
  EXPECT_NE(again.err.find("0 processes started"), std::string::npos) << again.err;
}
