#pragma once
// Shards of a study (docs/slurm.md): which runs a SLURM array task runs, where its shard
// database lives (node-local scratch) and where its consistent copies are published (the shared
// campaign directory beside the final db), and the SLURM files of `sinter campaign submit`.
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "sinter/campaign/store.hpp"
#include "sinter/campaign/study.hpp"

namespace sinter::campaign {

// "i/n": shard i of n, numbered from 0 like SLURM_ARRAY_TASK_ID with --array=0-(n-1).
struct ShardSpec {
  int index = 0, count = 1;
  std::string label() const;      // "2/4"
  std::string file_stem() const;  // "shard-002-of-004"
};
inline constexpr int kMaxShards = 10000;
// Throws InputError naming the text and what is wrong.
ShardSpec parse_shard_spec(const std::string& text);

// Expected cost of a run, for balancing only: particles (the work of a step) times a rate by
// size distribution (log-normal ~5x mono) and a factor 3 for the explicit scheme (README: 3-5x).
double expected_cost(const RunSpec& r);

// The shard (0..count-1) of every run of `s` (same order as s.runs). Deterministic (a function
// of the study alone), greedy longest-first onto the least loaded shard. Runs that share a
// packing stay together (it is generated once) unless there are fewer packings than shards.
std::vector<int> assign_shards(const Study& s, int count);
// The study restricted to the runs of one shard (ordinals and ids unchanged).
Study shard_study(const Study& s, const std::vector<int>& assignment, int index);

// <db without .db>.campaign: manifest, sbatch scripts, logs/, shards/ (published copies).
std::string campaign_dir(const std::string& db_path);

struct ShardPaths {
  std::filesystem::path local_dir, local_db, local_work;  // node-local scratch
  std::filesystem::path published_db, published_work;     // shared campaign directory
};
// scratch: empty means $TMPDIR, else /tmp.
ShardPaths shard_paths(const std::string& campaign_dir, const std::string& scratch,
                       const std::string& study, const ShardSpec& shard);

// Makes the local shard db the newest of the local one and the published copy (by the
// publish sequence number recorded in both), copying the published checkpoints and packings
// when the published copy wins. Throws InputError, changing nothing, for a published copy that
// is damaged or belongs to another shard or study. Returns a line saying what it did.
// The checks of restore_shard alone (nothing is written); the publish sequence number of the
// published copy, -1 when there is none.
long check_published_shard(const ShardPaths& p, const ShardSpec& shard, const std::string& study_sha256);
std::string restore_shard(const ShardPaths& p, const ShardSpec& shard, const std::string& study_sha256);

// Publishes the shard: packings and checkpoints of unfinished runs first (each copied to a
// temporary file and renamed), then the db (Store::publish_to), then the published checkpoints
// of runs now done are removed. Bumps the publish sequence number.
void publish_shard(Store& store, const ShardPaths& p);

// The published copy's status counts and publish time, or nullopt when it is not there yet.
struct PublishedShard {
  StatusCounts counts;
  std::string published_at;
  long publish_seq = 0;
};
std::optional<PublishedShard> read_published_shard(const std::filesystem::path& db, const std::string& study);

// `sinter campaign submit`: what it writes and runs.
struct SubmitOptions {
  std::string study_path, db_path;
  int shards = 0, max_parallel = 0, cpus_per_task = 1;
  std::string partition, time_limit, sinter_binary;
  std::vector<std::string> sbatch_args;
  bool dry_run = false;
};
struct SubmitPlan {
  std::string campaign_dir, manifest_path, array_script, merge_script;
  std::vector<std::string> array_command, merge_command;  // merge: "{array_job_id}" placeholder
};
// Validates, expands, assigns, writes manifest.json, array.sbatch, merge.sbatch (nothing is
// written when the study is bad or the campaign directory holds another submission).
SubmitPlan prepare_submit(const SubmitOptions& o);

// Runs prepare_submit, then (unless dry_run) `sbatch` for the array and for the merge job
// (afterany on the array); records the job ids in <campaign>/jobs.json for `campaign status`.
struct SubmitResult {
  SubmitPlan plan;
  std::string array_job_id, merge_job_id;  // empty for a dry run
};
SubmitResult submit_campaign(const SubmitOptions& o);

// `sinter campaign merge`: shard dbs named directly or by a manifest. Every shard is checked
// (exists, an intact sinter store) before anything is written; with `scratch` the merge runs on
// a copy there and the result is published over db_path (VACUUM INTO + rename), so that db_path
// may be on a network filesystem.
struct MergeOptions {
  std::string db_path, manifest, scratch;
  std::vector<std::string> shards;
  bool allow_missing = false;  // merge the shards that exist; the missing ones are listed
};
struct MergeResult {
  std::vector<std::pair<std::string, Store::MergeReport>> merged;
  std::vector<std::string> missing;
  std::string content_sha256;
};
MergeResult merge_shards(const MergeOptions& o);

// States of a campaign's jobs from squeue alone (no accounting database): "0" -> "RUNNING",
// ..., "merge" -> "PENDING". Empty when the jobs have left the queue; `error` says why squeue
// could not be asked.
struct QueueState {
  std::map<std::string, std::string> tasks;
  std::string error;
};
QueueState squeue_state(const std::string& array_job_id, const std::string& merge_job_id);

}  // namespace sinter::campaign
