// Child processes of the scheduler: one sintering run, or one packing.
#include "sinter/campaign/worker.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <new>
#include <sstream>
#include <system_error>

#include <fmt/format.h>

#include "sinter/campaign/study.hpp"
#include "sinter/binary_io.hpp"
#include "sinter/configuration.hpp"
#include "sinter/packing_generator.hpp"
#include "sinter/sample_fields.hpp"

#include "json_reader.hpp"

namespace fs = std::filesystem;

namespace sinter::campaign {

namespace {

volatile std::sig_atomic_t g_stop = 0;
extern "C" void on_stop_signal(int) { g_stop = 1; }

void install_stop_handlers() {
  struct sigaction sa{};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
}

double num(const nlohmann::json& j, const char* key) {
  auto it = j.find(key);
  if (it == j.end() || it->is_null()) return std::nan("");
  return it->get<double>();
}

void append_line(const std::string& path, const std::string& line) {
  int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) return;
  std::string l = line + "\n";
  ssize_t w = ::write(fd, l.data(), l.size());
  (void)w;
  ::fsync(fd);
  ::close(fd);
}

std::string now_iso() {
  auto t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

}  // namespace

std::string read_text_file(const std::string& path) {
  return read_file_bytes(path, kMaxJsonFileBytes, "text file");
}

nlohmann::json to_json(const Sample& s) {
  // NaN/inf become null (JSON has no NaN); sample_from_json maps null back to NaN.
  nlohmann::json j = nlohmann::json::object();
  for_each_sample_field([&](const auto& field) {
    const auto& v = s.*field.member;
    if constexpr (std::is_floating_point_v<std::decay_t<decltype(v)>>)
      j[field.name] = std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
    else
      j[field.name] = v;
  });
  return j;
}

Sample sample_from_json(const nlohmann::json& j) {
  Sample s;
  for_each_sample_field([&](const auto& field) {
    auto& v = s.*field.member;
    using T = std::decay_t<decltype(v)>;
    if constexpr (std::is_floating_point_v<T>)
      v = num(j, field.name);  // missing or null: NaN
    else
      v = j.at(field.name).template get<T>();
  });
  return s;
}

nlohmann::json to_json(const Summary& s) {
  nlohmann::json t = nlohmann::json::array();
  for (double v : s.time_to_density_s) t.push_back(std::isfinite(v) ? nlohmann::json(v) : nlohmann::json());
  auto d = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); };
  nlohmann::json j = {{"time_to_density_s", t},
          {"final_density", d(s.final_density)},
          {"final_mean_z", d(s.final_mean_z)},
          {"final_time_s", d(s.final_time_s)},
          {"steps", s.steps},
          {"failure", to_string(s.failure)},
          {"failure_message", s.failure_message},
          {"stop_reason", s.stop_reason},
          {"out_of_range_fraction", d(s.out_of_range_fraction)},
          {"law_evaluations", s.law_evaluations},
          {"cg_iterations_total", s.cg_iterations_total},
          {"neighbor_rebuilds", s.neighbor_rebuilds},
          {"solves", s.solves},
          {"rejected_steps", s.rejected_steps},
          {"factorizations", s.factorizations}};
  const auto oor = s.out_of_range_classes.counts();
  for (std::size_t k = 0; k < oor.size(); ++k) j[std::string("oor_") + OutOfRangeClasses::kNames[k]] = oor[k];
  return j;
}

Failure failure_from_string(const std::string& s) {
  for (Failure f : {Failure::none, Failure::diverged, Failure::singular, Failure::non_finite,
                    Failure::step_underflow, Failure::solver_stalled})
    if (to_string(f) == s) return f;
  throw InputError("unknown failure class '" + s + "'");
}

Summary summary_from_json(const nlohmann::json& j) {
  Summary s;
  const auto& t = j.at("time_to_density_s");
  for (std::size_t k = 0; k < s.time_to_density_s.size(); ++k)
    s.time_to_density_s[k] = t.at(k).is_null() ? std::nan("") : t.at(k).get<double>();
  s.final_density = num(j, "final_density");
  s.final_mean_z = num(j, "final_mean_z");
  s.final_time_s = num(j, "final_time_s");
  s.steps = j.at("steps").get<long>();
  s.failure = failure_from_string(j.at("failure").get<std::string>());
  s.failure_message = j.at("failure_message").get<std::string>();
  s.stop_reason = j.at("stop_reason").get<std::string>();
  s.out_of_range_fraction = num(j, "out_of_range_fraction");
  s.law_evaluations = j.at("law_evaluations").get<long>();
  s.cg_iterations_total = j.at("cg_iterations_total").get<long>();
  s.neighbor_rebuilds = j.at("neighbor_rebuilds").get<long>();
  s.solves = j.at("solves").get<long>();
  s.rejected_steps = j.at("rejected_steps").get<long>();
  s.factorizations = j.at("factorizations").get<long>();
  std::array<long, OutOfRangeClasses::kNames.size()> oor{};
  for (std::size_t k = 0; k < oor.size(); ++k) oor[k] = j.at(std::string("oor_") + OutOfRangeClasses::kNames[k]).get<long>();
  s.out_of_range_classes = OutOfRangeClasses::from_counts(oor);
  return s;
}

RunResult read_result(const std::string& path) {
  const std::string text = read_file_bytes(path, kMaxResultFileBytes, "run result");
  detail::check_json_depth(text, path);
  try {
    auto j = nlohmann::json::parse(text);
    if (j.value("format", "") != "sinter-run-result")
      throw InputError(path + ": not a sinter run result");
    RunResult r;
    for (const auto& s : j.at("samples")) r.samples.push_back(sample_from_json(s));
    r.summary = summary_from_json(j.at("summary"));
    if (j.contains("resumed_from_step") && !j["resumed_from_step"].is_null())
      r.resumed_from_step = j["resumed_from_step"].get<long>();
    return r;
  } catch (const nlohmann::json::exception& e) {
    throw InputError(fmt::format("{}: malformed run result ({})", path, e.what()));
  }
}

namespace {
// Maps what a child throws to its exit code, with the message on stderr for the engine's tail.
template <class F>
int guarded(const char* name, const std::string& params_path, F&& body) {
  auto resource = [name](const char* what) {
    // One line the engine shows as the failure message.
    std::fprintf(stderr, "sinter %s: out of a resource: %s\n", name, what);
    return kExitResource;
  };
  try {
    return body();
  } catch (const std::bad_alloc&) {
    return resource("out of memory (std::bad_alloc)");
  } catch (const InputError& e) {
    std::fprintf(stderr, "sinter %s: bad input: %s\n", name, e.what());
    return kExitBadInput;
  } catch (const nlohmann::json::exception& e) {
    std::fprintf(stderr, "sinter %s: bad input: %s: %s\n", name, params_path.c_str(), e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    if (is_resource_failure(e)) return resource(e.what());
    std::fprintf(stderr, "sinter %s: error: %s\n", name, e.what());
    return kExitInternal;
  }
}
}  // namespace

bool is_resource_failure(const std::exception& e) {
  if (dynamic_cast<const ResourceError*>(&e) || dynamic_cast<const std::bad_alloc*>(&e)) return true;
  const auto* s = dynamic_cast<const std::system_error*>(&e);  // std::filesystem errors among them
  return s && s->code().category() != std::iostream_category() && is_resource_errno(s->code().value());
}

int run_one(const RunOneOptions& o) {
  const fs::path dir = o.dir;
  const std::string log = (dir / "starts.log").string();
  const std::string ckpt = (dir / "checkpoint").string();
  const std::string result = (dir / "result.json").string();
  return guarded("run-one", o.params_path, [&] {
    fs::create_directories(dir);
    // One child per run at a time: an orphan of a killed engine may still be checkpointing.
    int lock = ::open((dir / "lock").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (lock < 0 && is_resource_errno(errno))
      throw_io_error((dir / "lock").string() + ": cannot open", errno);
    if (lock < 0 || ::flock(lock, LOCK_EX) != 0)
      throw std::runtime_error(fmt::format("{}: cannot lock ({})", (dir / "lock").string(),
                                           std::strerror(errno)));
    install_stop_handlers();
    const std::string me = fmt::format("pid={} at={}", getpid(), now_iso());
    if (fs::exists(result)) {
      try {
        read_result(result);
        append_line(log, "cached-result " + me);
        return 0;  // finished earlier; the engine died before recording it
      } catch (const InputError&) {
        fs::remove(result);
      }
    }
    // Threads are an execution setting given by the engine, not part of the run's parameters.
    auto doc = parse_json_file(o.params_path);
    if (doc.is_object()) doc.erase("threads");
    auto params = simulation_params_from_json(doc, o.params_path);
    params.threads = o.threads;

    std::optional<Simulation> sim;
    long resumed_from = -1;  // -1: a fresh start
    if (fs::exists(ckpt)) {
      try {
        sim.emplace(Simulation::restore(ckpt, params));
        const long step = sim->samples().empty() ? 0L : sim->samples().back().step;
        resumed_from = step;
        append_line(log, fmt::format("resume step={} samples={} {}", step,
                                     sim->samples().size(), me));
      } catch (const InputError& e) {
        // Checkpoints are written atomically, so this means a foreign or damaged file: keep it
        // for inspection and start over.
        std::fprintf(stderr, "warning: %s; starting the run from zero\n", e.what());
        fs::rename(ckpt, ckpt + ".unreadable");
        sim.reset();
        resumed_from = -1;
      }
    }
    if (!sim) {
      sim.emplace(read_configuration(o.packing_path), params);
      sim->save_checkpoint(ckpt);
      append_line(log, "fresh " + me);
    }
    using clock = std::chrono::steady_clock;
    auto last_ckpt = clock::now(), last_progress = clock::now() - std::chrono::hours(1);
    const auto every = std::chrono::duration<double>(o.checkpoint_s);
    const std::string progress = (dir / "progress.json").string();
    auto on_sample = [&](const Sample& s) {
      if (clock::now() - last_progress < std::chrono::seconds(1)) return;
      last_progress = clock::now();
      nlohmann::json p = {{"step", s.step}, {"t_s", s.t_s}, {"density", s.density},
                          {"mean_z", s.mean_z}};
      write_file_atomic(progress, p.dump());
    };
    auto pause = [&] { return g_stop != 0 || clock::now() - last_ckpt >= every; };
    while (!sim->stopped()) {
      sim->run(on_sample, pause);
      if (g_stop) {
        sim->save_checkpoint(ckpt);
        const long step = sim->samples().empty() ? 0 : sim->samples().back().step;
        append_line(log, fmt::format("interrupted step={} {}", step, me));
        return kExitInterrupted;
      }
      if (!sim->stopped()) {
        sim->save_checkpoint(ckpt);
        last_ckpt = clock::now();
      }
    }
    nlohmann::json out = {{"format", "sinter-run-result"}, {"version", 1}};
    out["samples"] = nlohmann::json::array();
    for (const auto& s : sim->samples()) out["samples"].push_back(to_json(s));
    out["summary"] = to_json(sim->summary());
    out["resumed_from_step"] = nullptr;
    if (resumed_from >= 0) out["resumed_from_step"] = resumed_from;
    write_file_atomic(result, out.dump());
    append_line(log, fmt::format("finished steps={} samples={} {}", sim->summary().steps,
                                 sim->samples().size(), me));
    return 0;
  });
}

int make_packing(const MakePackingOptions& o) {
  return guarded("make-packing", o.params_path, [&] {
    auto doc = parse_json_file(o.params_path);
    if (doc.is_object()) doc.erase("threads");
    Configuration c;
    if (doc.is_object() && doc.contains("file")) {
      // A setup read from a file: checked against the digest the study was planned with.
      if (!doc["file"].is_string() || !doc["sha256"].is_string())
        throw InputError(o.params_path + ": a packing file's task needs \"file\" and \"sha256\" strings");
      c = read_planned_packing(doc["file"].get<std::string>(), doc["sha256"].get<std::string>());
    } else {
      auto params = packing_params_from_json(doc, o.params_path);
      params.threads = o.threads;
      c = generate_packing(params);
    }
    // Atomic: a temporary file with the same extension (the format follows it), then rename.
    fs::path out = o.out_path;
    fs::path tmp = out.parent_path() /
                   fmt::format("{}.tmp{}{}", out.stem().string(), getpid(), out.extension().string());
    write_configuration(c, tmp.string());
    fs::rename(tmp, out);
    return 0;
  });
}

}  // namespace sinter::campaign
