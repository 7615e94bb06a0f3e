#pragma once
// The campaign engine: a local pool of child processes (one per packing or run, each in its own
// process group), the only writer of the store. Resumable: run it again to continue.
#include <string>

#include "sinter/campaign/store.hpp"

namespace sinter::campaign {

struct Study;

struct CampaignOptions {
  std::string study_path;
  std::string db_path;        // empty: results/<study>.db (relative to the current directory)
  std::string workdir;        // empty: the one recorded in the db, else <db without .db>.work
  int jobs = 0;               // 0: hardware threads / threads_per_run
  int threads_per_run = 1;
  // The campaign's last task takes the threads the running ones leave idle. Off by default: a
  // run's last bits depend on its thread count, so results would depend on the schedule.
  bool widen_tail = false;
  double timeout_s = 0;       // per run attempt (not packings); 0: none. On timeout the process group gets SIGTERM
                              // (checkpoint), then SIGKILL after kill_grace_s.
  double checkpoint_s = 30;   // children checkpoint this often
  double kill_grace_s = 20;
  int max_attempts = 3;       // for retryable failures (signal, timeout, lost result)
  bool retry_failed = false;  // re-queue failed runs of the study (attempt counters reset)
  std::string sinter_binary;  // the executable children run; empty: this one (/proc/self/exe)
  bool quiet = false;
  // Shard mode (docs/slurm.md): "i/n" runs only shard i's runs, in a shard db under `scratch`
  // (empty: $TMPDIR, else /tmp), published to <db>.campaign/shards after each finished run,
  // every publish_s seconds and when it stops; it starts from the published copy if newer.
  std::string shard, scratch;
  double publish_s = 300;
};

struct CampaignReport {
  StatusCounts counts;
  int launched = 0, skipped_done = 0;
  bool interrupted = false;
  std::string resource_stop;  // what ran out, when the engine stopped early for it
  std::string db_path, workdir;
  // 75 (EX_TEMPFAIL): stopped for a resource; the same command later finishes the campaign.
  int exit_code() const {
    return interrupted ? 130 : !resource_stop.empty() ? 75 : (counts.failed > 0 ? 1 : 0);
  }
};

// Validates the study first (nothing is created for a bad study), then runs what is not done.
CampaignReport run_campaign(const CampaignOptions& o);

std::string default_db_path(const Study& s);
std::string default_workdir(const std::string& db_path);

}  // namespace sinter::campaign
