// The campaign engine: claims tasks from the store, runs each in a child process (fork + exec of
// `sinter campaign run-one` / `make-packing`, own process group), classifies how it ended and
// records the result. Single-threaded; signals are taken synchronously with sigtimedwait.
#include "sinter/campaign/scheduler.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <thread>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "sinter/campaign/provenance.hpp"
#include "sinter/campaign/shard.hpp"
#include "sinter/campaign/study.hpp"
#include "sinter/campaign/worker.hpp"
#include "sinter/binary_io.hpp"
#include "sinter/configuration.hpp"

#include "json_reader.hpp"

namespace fs = std::filesystem;
using clock_type = std::chrono::steady_clock;

namespace sinter::campaign {

std::string default_db_path(const Study& s) { return (fs::path("results") / (s.name + ".db")).string(); }

std::string default_workdir(const std::string& db_path) {
  fs::path p = db_path;
  return (p.parent_path() / (p.stem().string() + ".work")).string();
}

namespace {

enum class Reason { none, timeout, interrupt };

struct Child {
  ClaimedTask task;
  pid_t pid = 0;
  clock_type::time_point started;
  std::optional<clock_type::time_point> term_sent;
  Reason reason = Reason::none;
  std::string dir, stderr_path, out_path;
  std::uintmax_t stderr_offset = 0;
  int threads = 1;
};

std::string signal_name(int sig) {
  const char* d = sigabbrev_np(sig);
  return d ? fmt::format("SIG{}", d) : fmt::format("signal {}", sig);
}

std::string tail_of(const std::string& path, std::uintmax_t from, std::size_t max_bytes = 4000) {
  std::error_code ec;
  auto size = fs::file_size(path, ec);
  if (ec || size <= from) return "";
  std::uintmax_t start = std::max<std::uintmax_t>(from, size > max_bytes ? size - max_bytes : 0);
  FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return "";
  std::fseek(f, static_cast<long>(start), SEEK_SET);
  std::string s(static_cast<std::size_t>(size - start), '\0');
  s.resize(std::fread(s.data(), 1, s.size(), f));
  std::fclose(f);
  return s;
}

std::string trim_right(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

std::string last_line(const std::string& text) {
  const std::string s = trim_right(text);
  const auto nl = s.rfind('\n');
  return nl == std::string::npos ? s : s.substr(nl + 1);
}


std::string self_exe() {
  std::error_code ec;
  auto p = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw std::runtime_error("cannot find the sinter executable (/proc/self/exe)");
  return p.string();
}

// Resolves a path stored relative to the db's directory.
std::string resolve(const fs::path& base, const std::string& p) {
  fs::path q = p;
  return q.is_absolute() ? q.string() : (base / q).lexically_normal().string();
}
std::string relative_to(const fs::path& base, const fs::path& p) {
  auto r = fs::absolute(p).lexically_normal().lexically_relative(fs::absolute(base).lexically_normal());
  if (r.empty() || *r.begin() == "..") return fs::absolute(p).lexically_normal().string();
  return r.string();
}

class Engine {
 public:
  Engine(const CampaignOptions& o, const Study& s, Store& store, const std::string& db_path,
         const std::string& workdir)
      : o_(o), study_(s), store_(store), db_dir_(fs::absolute(db_path).parent_path()),
        workdir_(fs::absolute(workdir)), me_(current_owner()) {
    jobs_ = o.jobs > 0 ? o.jobs
                       : std::max(1, static_cast<int>(std::thread::hardware_concurrency()) /
                                         std::max(1, o.threads_per_run));
    exe_ = o.sinter_binary.empty() ? self_exe() : o.sinter_binary;
    prov_ = engine_provenance(jobs_, o.threads_per_run);
    prov_.study = s.name;
    prov_.study_sha256 = s.file_sha256;
    for (const auto& r : s.runs)
      if (r.packing.params.contains("seed") && r.packing.params["seed"].is_number())
        seed_[r.id] = r.packing.params["seed"].get<std::int64_t>();
    tty_ = !o.quiet && isatty(STDERR_FILENO);
    if (!o.shard.empty()) {
      prov_.shard = o.shard;
      auto env = [](const char* k) { const char* v = std::getenv(k); return std::string(v ? v : ""); };
      prov_.slurm_job_id = env("SLURM_ARRAY_JOB_ID").empty() ? env("SLURM_JOB_ID") : env("SLURM_ARRAY_JOB_ID");
      prov_.slurm_array_task_id = env("SLURM_ARRAY_TASK_ID");
    }
  }

  // Called after each recorded run, every publish_s while running, and when the engine stops.
  void on_publish(std::function<void()> f) { publish_ = std::move(f); }

  CampaignReport run();

 private:
  void launch(const ClaimedTask& t);
  void reap();
  void finish(Child& c, int status, const rusage& ru);
  void enforce_timeouts();
  void signal_all(int sig, Reason why);
  void heartbeat();
  void print_event(const std::string& line);
  void draw_progress(bool force);
  void stop_for_resource(const std::string& message);
  int threads_in_use() const {
    int n = 0;
    for (const auto& [pid, c] : children_) n += c.threads;
    return n;
  }

  const CampaignOptions& o_;
  const Study& study_;
  Store& store_;
  fs::path db_dir_, workdir_;
  Owner me_;
  ProvenanceInfo prov_;
  std::map<std::string, std::int64_t> seed_;
  std::string exe_;
  int jobs_ = 1;
  bool tty_ = false;
  bool stopping_ = false;
  std::string resource_stop_;  // what ran out; non-empty: start no new task
  std::map<pid_t, Child> children_;
  std::function<void()> publish_;
  clock_type::time_point last_publish_ = clock_type::now();
  void publish();
  int launched_ = 0;
  clock_type::time_point t0_ = clock_type::now();
  clock_type::time_point last_draw_{}, last_beat_{}, last_takeover_{};
  std::string last_line_;
};

void Engine::publish() {
  if (!publish_) return;
  last_publish_ = clock_type::now();
  try {
    publish_();
  } catch (const std::exception& e) {
    // The local shard keeps everything; the next publish (or the next task) catches up.
    print_event(fmt::format("publishing the shard failed: {}", e.what()));
    if (is_resource_failure(e)) stop_for_resource(fmt::format("publishing the shard: {}", e.what()));
  }
}

void Engine::stop_for_resource(const std::string& message) {
  if (!resource_stop_.empty()) return;
  resource_stop_ = message;
  print_event(fmt::format("stopping: {}\n  no new task starts; tasks already running finish or "
                          "checkpoint. What is done is kept: free the resource, then run the same "
                          "command again.",
                          message));
}

void Engine::print_event(const std::string& line) {
  if (o_.quiet) return;
  if (tty_) std::fputs("\r\033[K", stderr);
  std::fprintf(stderr, "%s\n", line.c_str());
  draw_progress(true);
}

void Engine::draw_progress(bool force) {
  // A terminal gets a live line; a log file gets a plain line every minute.
  if (o_.quiet) return;
  auto now = clock_type::now();
  if (!force && now - last_draw_ < (tty_ ? std::chrono::milliseconds(500) : std::chrono::milliseconds(60000)))
    return;
  if (!tty_ && force) return;
  last_draw_ = now;
  auto c = store_.counts(study_.name);
  const auto eta_s = store_.eta_s(study_.name, jobs_);
  const std::string eta = eta_s ? fmt_duration(*eta_s) : "?";
  std::string densities;
  for (const auto& [pid, ch] : children_)
    if (ch.task.kind == TaskKind::run)
      if (auto d = store_.progress_density(ch.task.id)) densities += fmt::format(" {:.3f}", *d);
  if (!densities.empty()) densities = "  density" + densities;
  const auto pk = store_.packing_counts(study_.name);
  std::string packings;
  if (pk.total > pk.done) packings = fmt::format("  packings {}/{}", pk.done, pk.total);
  std::string line = fmt::format("[{}] {}{}{}  ETA {}", study_.name, status_text(c), packings, densities, eta);
  if (tty_)
    std::fprintf(stderr, "\r\033[K%s", line.c_str());
  else
    std::fprintf(stderr, "%s\n", line.c_str());
  std::fflush(stderr);
}

void Engine::launch(const ClaimedTask& t) {
  Child c;
  c.task = t;
  std::vector<std::string> args;
  // Nothing else left to start: this task gets every thread the running ones leave free.
  c.threads = std::max(1, o_.threads_per_run);
  bool last = o_.widen_tail;
  if (last)
    for (const auto& x : store_.expected_costs(study_.name)) last = last && (x.status == "running");
  if (last) c.threads = std::max(c.threads, jobs_ * c.threads - threads_in_use());
  const std::string threads = std::to_string(c.threads);
  if (t.kind == TaskKind::run) {
    c.dir = (workdir_ / "runs" / t.id).string();
    fs::create_directories(c.dir);
    const std::string params = c.dir + "/params.json";
    write_file_atomic(params, t.params);
    auto art = store_.packing_artifact(t.packing_id);
    if (!art) throw std::runtime_error("run " + t.id + ": its packing is not done");
    const std::string packing = resolve(db_dir_, *art);
    if (!fs::exists(packing)) {
      print_event(fmt::format("packing file {} is missing: generating it again", packing));
      store_.release_for_missing_packing(t, me_);
      return;
    }
    c.stderr_path = c.dir + "/stderr.log";
    args = {exe_, "campaign", "run-one", "--params", params, "--packing", packing, "--dir", c.dir, "--threads", threads,
            "--checkpoint-s", fmt::format("{}", o_.checkpoint_s)};
  } else {
    c.dir = (workdir_ / "packings").string();
    fs::create_directories(c.dir);
    const std::string params = c.dir + "/" + t.id + ".json";
    write_file_atomic(params, t.params);
    c.out_path = c.dir + "/" + t.id + ".sinp";
    c.stderr_path = c.dir + "/" + t.id + ".stderr.log";
    args = {exe_, "campaign", "make-packing", "--params", params, "--out", c.out_path,
            "--threads", threads};
  }
  int err = ::open(c.stderr_path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (err < 0 && is_resource_errno(errno)) throw_io_error(c.stderr_path + ": cannot open", errno);
  if (err < 0)
    throw std::runtime_error(fmt::format("{}: cannot open ({})", c.stderr_path, std::strerror(errno)));
  std::string header = fmt::format("=== attempt {} (engine pid {})\n", t.attempt, me_.pid);
  if (::write(err, header.data(), header.size()) < 0) {}
  c.stderr_offset = fs::file_size(c.stderr_path);

  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t parent = getpid();
  pid_t pid = fork();
  if (pid < 0) {
    const int e = errno;
    ::close(err);
    if (e == EAGAIN || e == ENOMEM) throw ResourceError(fmt::format("fork failed: {}", std::strerror(e)));
    throw std::runtime_error(fmt::format("fork failed: {}", std::strerror(e)));
  }
  if (pid == 0) {
    // Child: own process group (a terminal's Ctrl-C reaches only the engine, which forwards
    // it), SIGTERM when the engine dies (so an orphan checkpoints and exits), signals unblocked.
    setpgid(0, 0);
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (getppid() != parent) _exit(kExitInterrupted);
    sigset_t none;
    sigemptyset(&none);
    sigprocmask(SIG_SETMASK, &none, nullptr);
    std::signal(SIGPIPE, SIG_DFL);
    int devnull = ::open("/dev/null", O_RDONLY);
    if (devnull >= 0) {
      dup2(devnull, STDIN_FILENO);
      if (devnull != STDIN_FILENO) ::close(devnull);
    }
    dup2(err, STDOUT_FILENO);
    dup2(err, STDERR_FILENO);
    execv(argv[0], argv.data());
    std::fprintf(stderr, "exec %s failed: %s\n", argv[0], std::strerror(errno));
    _exit(127);
  }
  ::close(err);
  setpgid(pid, pid);  // also from the parent: no window where killpg would miss the child
  c.pid = pid;
  c.started = clock_type::now();
  store_.set_child(t.id, pid, me_);
  children_.emplace(pid, std::move(c));
  ++launched_;
}

void Engine::signal_all(int sig, Reason why) {
  for (auto& [pid, c] : children_) {
    killpg(pid, sig);
    if (why != Reason::none && c.reason == Reason::none) c.reason = why;
    if (!c.term_sent) c.term_sent = clock_type::now();
  }
}

void Engine::enforce_timeouts() {
  auto now = clock_type::now();
  for (auto& [pid, c] : children_) {
    // Runs only: a packing has no checkpoint, so a retry after a timeout could never progress.
    if (!c.term_sent && o_.timeout_s > 0 && c.task.kind == TaskKind::run &&
        std::chrono::duration<double>(now - c.started).count() > o_.timeout_s) {
      killpg(pid, SIGTERM);  // the run checkpoints first
      c.reason = Reason::timeout;
      c.term_sent = now;
    } else if (c.term_sent &&
               std::chrono::duration<double>(now - *c.term_sent).count() > o_.kill_grace_s) {
      killpg(pid, SIGKILL);
    }
  }
}

void Engine::reap() {
  for (;;) {
    int status = 0;
    rusage ru{};
    pid_t pid = wait4(-1, &status, WNOHANG, &ru);
    if (pid <= 0) return;
    auto it = children_.find(pid);
    if (it == children_.end()) continue;
    killpg(pid, SIGKILL);  // whatever the child left behind in its group
    finish(it->second, status, ru);
    children_.erase(it);
  }
}

void Engine::finish(Child& c, int status, const rusage& ru) {
  AttemptOutcome o;
  o.child_pid = c.pid;
  o.wall_s = std::chrono::duration<double>(clock_type::now() - c.started).count();
  o.user_s = static_cast<double>(ru.ru_utime.tv_sec) + 1e-6 * static_cast<double>(ru.ru_utime.tv_usec);
  o.sys_s = static_cast<double>(ru.ru_stime.tv_sec) + 1e-6 * static_cast<double>(ru.ru_stime.tv_usec);
  o.peak_rss_kb = ru.ru_maxrss;
  o.stderr_tail = tail_of(c.stderr_path, c.stderr_offset);
  bool retryable = false;
  std::optional<RunResult> result;
  std::string artifact;
  const bool is_run = c.task.kind == TaskKind::run;
  const std::string what = fmt::format("{} {}", is_run ? "run" : "packing", c.task.id.substr(0, 12));

  if (WIFEXITED(status)) {
    int code = WEXITSTATUS(status);
    o.exit_code = code;
    if (code == 0) {
      try {
        if (is_run) {
          result = read_result(c.dir + "/result.json");
          o.resumed_from_step = result->resumed_from_step;
          if (result->summary.failure != Failure::none) {
            o.status = "failed";
            o.failure_class = to_string(result->summary.failure);
            o.failure_message = result->summary.failure_message;
          } else {
            o.status = "done";
          }
        } else {
          read_configuration(c.out_path);  // checksummed: proves the file is whole
          artifact = relative_to(db_dir_, c.out_path);
          o.status = "done";
        }
      } catch (const std::exception& e) {
        o.failure_class = is_resource_failure(e) ? "resource" : "lost_result";
        o.failure_message = e.what();
        retryable = true;
      }
    } else if (code == kExitInterrupted) {
      if (c.reason == Reason::timeout) {
        o.failure_class = "timeout";
        o.failure_message = fmt::format("exceeded --timeout-s {} (checkpointed)", o_.timeout_s);
        retryable = true;
      } else {
        o.status = "interrupted";
        o.failure_class = "interrupted";
        o.failure_message = "checkpointed on request";
      }
    } else if (code == kExitResource) {
      o.failure_class = "resource";
      o.failure_message = last_line(o.stderr_tail);
    } else if (code == kExitBadInput) {
      o.failure_class = "bad_input";
      o.failure_message = "the child rejected its input (see stderr_tail)";
    } else {
      o.failure_class = "exit_code";
      o.failure_message = fmt::format("exited with code {}", code);
    }
  } else if (WIFSIGNALED(status)) {
    int sig = WTERMSIG(status);
    o.term_signal = sig;
    if (c.reason == Reason::timeout) {
      o.failure_class = "timeout";
      o.failure_message = fmt::format("exceeded --timeout-s {}; killed by {}", o_.timeout_s, signal_name(sig));
      retryable = true;
    } else if (sig == SIGXFSZ) {
      o.failure_class = "resource";
      o.failure_message = "killed by SIGXFSZ: a file reached the file size limit (ulimit -f)";
    } else if (c.reason == Reason::interrupt) {
      o.status = "interrupted";
      o.failure_class = "interrupted";
      o.failure_message = fmt::format("killed by {} while stopping", signal_name(sig));
    } else {
      o.failure_class = "signal";
      o.failure_message = fmt::format("killed by {}", signal_name(sig));
      retryable = true;
    }
  }
  if (o.failure_class == "resource") {
    // Not the task's fault and not counted against --max-attempts: it waits, resumable, for
    // the next engine after the resource is back.
    o.status = "interrupted";
    stop_for_resource(fmt::format("{}: {}", what, o.failure_message));
  }
  if (o.status.empty()) {
    // A failure: retry if the class allows and attempts remain (interruptions do not count).
    const int failures = store_.failures(c.task.id);
    o.status = retryable && failures + 1 < o_.max_attempts ? "queued" : "failed";
  }
  ProvenanceInfo prov = prov_;
  if (auto s = seed_.find(c.task.id); s != seed_.end()) prov.seed = s->second;
  if (!store_.finish_attempt(c.task, me_, o, result ? &result->samples : nullptr,
                             result ? &result->summary : nullptr, is_run && result ? &prov : nullptr,
                             artifact)) {
    // Another engine took the task over meanwhile: its result and checkpoint are now that
    // engine's to record (run-one returns a cached result at once), so delete nothing.
    print_event(fmt::format("{}: taken over by another engine; its files are left for it", what));
    return;
  }
  if (is_run && (o.status == "done" || o.status == "failed")) publish();
  if (is_run && result) {
    // Recorded: the checkpoint and result are no longer needed (starts.log/stderr.log stay).
    std::error_code ec;
    fs::remove(c.dir + "/checkpoint", ec);
    fs::remove(c.dir + "/result.json", ec);
    fs::remove(c.dir + "/progress.json", ec);
  }
  std::string blocked;
  if (!is_run && o.status == "failed") {
    int n = store_.fail_runs_of_packing(c.task.id, o.failure_message + ": " + o.stderr_tail);
    blocked = fmt::format("; {} runs cannot start", n);
  }
  std::string tail = trim_right(o.stderr_tail);
  if (tail.size() > 300) tail = "..." + tail.substr(tail.size() - 300);
  std::string line;
  if (o.status == "done")
    line = fmt::format("{} done in {}", what, fmt_duration(o.wall_s));
  else if (o.failure_class == "resource")
    return;  // stop_for_resource said it
  else if (o.status == "interrupted")
    line = fmt::format("{} interrupted (checkpointed)", what);
  else
    line = fmt::format("{} {} ({}: {}){}{}", what, o.status == "queued" ? "will be retried" : "failed",
                       o.failure_class, o.failure_message, blocked,
                       tail.empty() ? "" : "\n  stderr: " + tail);
  if (is_run || o.status != "done") print_event(line);
}

void Engine::heartbeat() {
  std::vector<Store::Progress> progress;
  for (auto& [pid, c] : children_) {
    if (c.task.kind != TaskKind::run) continue;
    try {
      const std::string text = read_text_file(c.dir + "/progress.json");
      detail::check_json_depth(text, c.dir + "/progress.json");
      auto j = nlohmann::json::parse(text);
      progress.push_back({c.task.id, j.value("t_s", 0.0), j.value("density", 0.0), j.value("mean_z", 0.0)});
    } catch (const std::exception&) {
    }
  }
  store_.heartbeat(me_, progress);
}

CampaignReport Engine::run() {
  CampaignReport rep;
  {
    auto c = store_.counts(study_.name);
    rep.skipped_done = static_cast<int>(c.done);
    if (!o_.quiet)
      std::fprintf(stderr, "[%s] %ld runs (%ld done, %ld to run), %zu packings; %d jobs x %d threads\n",
                   study_.name.c_str(), c.total, c.done, c.total - c.done - c.failed,
                   study_.packings.size(), jobs_, std::max(1, o_.threads_per_run));
  }
  sigset_t set, old;
  sigemptyset(&set);
  for (int s : {SIGINT, SIGTERM, SIGHUP, SIGCHLD}) sigaddset(&set, s);
  sigprocmask(SIG_BLOCK, &set, &old);
  auto old_pipe = std::signal(SIGPIPE, SIG_IGN);
  bool waiting_note = false;
  try {
    for (;;) {
      reap();
      enforce_timeouts();
      auto now = clock_type::now();
      if (now - last_beat_ > std::chrono::seconds(2)) {
        heartbeat();
        last_beat_ = now;
      }
      if (publish_ && now - last_publish_ > std::chrono::duration<double>(o_.publish_s)) publish();
      if (now - last_takeover_ > std::chrono::seconds(10)) {
        store_.take_over_dead(me_);  // another engine on this db may have died meanwhile
        last_takeover_ = now;
      }
      bool idle = false;
      if (!stopping_ && resource_stop_.empty()) {
        // Slots are counted in threads (with --widen-tail the last task takes the idle ones).
        while (threads_in_use() + std::max(1, o_.threads_per_run) <= jobs_ * std::max(1, o_.threads_per_run) &&
               resource_stop_.empty()) {
          auto t = store_.claim_next(study_.name, me_);
          if (!t) break;
          try {
            launch(*t);
          } catch (const std::exception& e) {
            if (!is_resource_failure(e)) throw;
            AttemptOutcome o;
            o.status = "interrupted";
            o.failure_class = "resource";
            o.failure_message = fmt::format("starting it: {}", e.what());
            (void)store_.finish_attempt(*t, me_, o, nullptr, nullptr, nullptr);
            stop_for_resource(fmt::format("{} {}: {}", t->kind == TaskKind::run ? "run" : "packing",
                                          t->id.substr(0, 12), o.failure_message));
          }
        }
        if (children_.empty()) {
          if (store_.foreign_running(study_.name, me_) == 0) break;
          if (!waiting_note)
            print_event("waiting: other runs of this study are in progress in another engine");
          waiting_note = true;
          idle = true;
        }
      } else if (children_.empty()) {
        break;
      }
      draw_progress(false);
      timespec ts{0, idle ? 1000000000L - 1 : 200000000L};
      siginfo_t info{};
      int sig = sigtimedwait(&set, &info, &ts);
      if (sig == SIGINT || sig == SIGTERM || sig == SIGHUP) {
        if (!stopping_) {
          stopping_ = true;
          rep.interrupted = true;
          print_event(fmt::format("{} received: asking {} running children to checkpoint and exit",
                                  signal_name(sig), children_.size()));
          signal_all(SIGTERM, Reason::interrupt);
        } else {
          print_event("second signal: killing the children");
          signal_all(SIGKILL, Reason::interrupt);
        }
      }
    }
  } catch (...) {
    signal_all(SIGTERM, Reason::interrupt);
    sigprocmask(SIG_SETMASK, &old, nullptr);
    std::signal(SIGPIPE, old_pipe);
    throw;
  }
  publish();  // the children have checkpointed and exited: publish what they left
  sigprocmask(SIG_SETMASK, &old, nullptr);
  std::signal(SIGPIPE, old_pipe);
  if (tty_) std::fputs("\r\033[K", stderr);
  rep.counts = store_.counts(study_.name);
  rep.launched = launched_;
  rep.resource_stop = resource_stop_;
  if (!o_.quiet) {
    double elapsed = std::chrono::duration<double>(clock_type::now() - t0_).count();
    std::fprintf(stderr, "[%s] %s in %s (%d processes started)%s\n", study_.name.c_str(),
                 status_text(rep.counts).c_str(), fmt_duration(elapsed).c_str(), launched_,
                 rep.interrupted ? "; interrupted: run the same command again to resume" :
                 !rep.resource_stop.empty() ? "; stopped early, out of a resource (above): run the "
                                              "same command again once it is back" : "");
  }
  return rep;
}

}  // namespace

namespace {

// One array task: the shard's runs in a node-local db, published to the campaign directory.
CampaignReport run_shard(const CampaignOptions& o, const Study& full) {
  const ShardSpec shard = parse_shard_spec(o.shard);
  const std::string db_path = o.db_path.empty() ? default_db_path(full) : o.db_path;
  const std::string cdir = campaign_dir(db_path);
  const fs::path manifest = fs::path(cdir) / "manifest.json";
  if (fs::exists(manifest)) {
    auto m = nlohmann::json::parse(read_text_file(manifest.string()), nullptr, false);
    if (!m.is_object()) throw InputError(manifest.string() + ": not a readable manifest");
    if (m.value("shards", 0) != shard.count)
      throw InputError(fmt::format("--shard {}: {} was submitted with {} shards", o.shard,
                                   manifest.string(), m.value("shards", 0)));
    if (m.value("study_sha256", std::string()) != full.file_sha256)
      throw InputError(fmt::format("{}: the study file {} changed since it was submitted (sha256 "
                                   "{}, now {}): its run ids would differ",
                                   manifest.string(), o.study_path,
                                   short_id(m.value("study_sha256", std::string())),
                                   short_id(full.file_sha256)));
  }
  const Study study = shard_study(full, assign_shards(full, shard.count), shard.index);
  const ShardPaths paths = shard_paths(cdir, o.scratch, full.name, shard);
  check_published_shard(paths, shard, full.file_sha256);  // a damaged copy stops us here
  fs::create_directories(paths.local_dir);
  // One engine per shard on this node (SLURM runs one task per shard at a time).
  const std::string lock_path = (paths.local_dir / "lock").string();
  int lock = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock < 0) throw_io_error(lock_path + ": cannot open", errno);
  if (flock(lock, LOCK_EX | LOCK_NB) != 0) {
    ::close(lock);
    throw InputError(fmt::format("--shard {}: another engine runs this shard here ({} is locked)",
                                 o.shard, lock_path));
  }
  struct Unlock { int fd; ~Unlock() { ::close(fd); } } unlock{lock};
  const std::string restored = restore_shard(paths, shard, full.file_sha256);
  if (!o.quiet)
    std::fprintf(stderr, "[%s] shard %s: %zu of %zu runs; %s\n", full.name.c_str(),
                 o.shard.c_str(), study.runs.size(), full.runs.size(), restored.c_str());

  Store store(Db::open(paths.local_db.string(), OpenMode::read_write));
  store.set_meta("workdir", paths.local_work.filename().string());
  store.set_meta("shard", shard.label());
  store.set_meta("shard_study_sha256", full.file_sha256);
  fs::create_directories(paths.local_work / "runs");
  fs::create_directories(paths.local_work / "packings");
  store.register_study(study);
  if (o.retry_failed) store.requeue_failed();  // the shard db holds this study's tasks only
  // The shard is ours alone: whatever is 'running' in it was left by an earlier task.
  int taken = store.interrupt_running("the array task that ran it ended; resumed from its checkpoint");
  if (taken > 0 && !o.quiet)
    std::fprintf(stderr, "[%s] shard %s: %d runs left running by an earlier task continue\n",
                 full.name.c_str(), o.shard.c_str(), taken);
  Engine engine(o, study, store, paths.local_db.string(), paths.local_work.string());
  engine.on_publish([&] { publish_shard(store, paths); });
  auto rep = engine.run();
  rep.db_path = paths.local_db.string();
  rep.workdir = paths.local_work.string();
  return rep;
}

}  // namespace

CampaignReport run_campaign(const CampaignOptions& o) {
  Study study = load_study(o.study_path);  // throws before anything is created
  if (!o.shard.empty()) return run_shard(o, study);
  std::string db_path = o.db_path.empty() ? default_db_path(study) : o.db_path;

  // Create the db's directory only now, and remove what we created if opening fails.
  fs::path dir = fs::absolute(db_path).parent_path();
  std::vector<fs::path> created;
  for (fs::path p = dir; !p.empty() && !fs::exists(p); p = p.parent_path()) created.push_back(p);
  std::optional<Store> store;
  try {
    for (auto it = created.rbegin(); it != created.rend(); ++it) {
      std::error_code ec;
      if (!fs::create_directory(*it, ec) && ec)
        throw InputError(fmt::format("{}: cannot create directory {} ({})", db_path,
                                     it->string(), ec.message()));
    }
    store.emplace(Db::open(db_path, OpenMode::read_write));
  } catch (...) {
    for (const auto& p : created) {
      std::error_code ec;
      fs::remove(p, ec);
    }
    throw;
  }
  std::string workdir = o.workdir;
  auto recorded = store->meta("workdir");
  if (workdir.empty())
    workdir = recorded ? resolve(dir, *recorded) : default_workdir(db_path);
  if (!recorded) store->set_meta("workdir", relative_to(dir, workdir));
  else if (fs::absolute(resolve(dir, *recorded)).lexically_normal() != fs::absolute(workdir).lexically_normal())
    std::fprintf(stderr, "warning: --workdir %s differs from the one recorded in %s (%s): "
                 "checkpoints there will not be found\n", workdir.c_str(), db_path.c_str(),
                 recorded->c_str());
  fs::create_directories(fs::path(workdir) / "runs");
  fs::create_directories(fs::path(workdir) / "packings");

  store->register_study(study);
  if (o.retry_failed) store->requeue_failed(study.name);
  const Owner me = current_owner();
  int taken = store->take_over_dead(me);
  if (taken > 0 && !o.quiet)
    std::fprintf(stderr, "[%s] took over %d tasks left running by a dead engine\n",
                 study.name.c_str(), taken);
  Engine engine(o, study, *store, db_path, workdir);
  auto rep = engine.run();
  rep.db_path = db_path;
  rep.workdir = workdir;
  return rep;
}

}  // namespace sinter::campaign
