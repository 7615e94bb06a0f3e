// Provenance and process identity (Linux /proc).
#include "sinter/campaign/provenance.hpp"

#include <sys/utsname.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <thread>

#include <fmt/format.h>

namespace sinter::campaign {

namespace {
std::string trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  return s;
}
std::string read_first_line(const std::string& path) {
  std::ifstream f(path);
  std::string line;
  std::getline(f, line);
  return trim(line);
}
std::string shell_quote(const std::string& s) {
  std::string r = "'";
  for (char c : s) r += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return r + "'";
}
}  // namespace

std::string boot_id() { return read_first_line("/proc/sys/kernel/random/boot_id"); }

std::string host_name() {
  char buf[256] = {};
  if (gethostname(buf, sizeof buf - 1) != 0) return "unknown";
  return buf;
}

std::optional<long long> process_start_ticks(int pid) {
  std::ifstream f(fmt::format("/proc/{}/stat", pid));
  std::string all;
  if (!std::getline(f, all)) return std::nullopt;
  // The command name (field 2) may contain spaces and parentheses: parse after the last ')'.
  auto close = all.rfind(')');
  if (close == std::string::npos) return std::nullopt;
  std::istringstream rest(all.substr(close + 2));
  std::string field;
  // Fields 3.. : state is field 3, starttime is field 22.
  for (int k = 3; k <= 22; ++k) {
    if (!(rest >> field)) return std::nullopt;
    if (k == 3 && field == "Z") return std::nullopt;  // a zombie is dead for our purposes
  }
  return std::stoll(field);
}

Owner current_owner() {
  Owner o;
  o.pid = static_cast<int>(getpid());
  o.start_ticks = process_start_ticks(o.pid).value_or(0);
  o.boot_id = boot_id();
  o.host = host_name();
  return o;
}

bool owner_alive(const Owner& o) {
  if (o.pid <= 0) return false;
  if (o.boot_id != boot_id()) return false;  // the machine rebooted since
  if (!o.host.empty() && o.host != host_name()) return true;  // cannot tell: assume alive
  auto t = process_start_ticks(o.pid);
  return t && *t == o.start_ticks;
}

std::string git_describe_source() {
  std::string cmd = fmt::format("git -C {} describe --always --dirty 2>/dev/null",
                                shell_quote(SINTER_SOURCE_DIR));
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return "";
  char buf[256];
  std::string out;
  while (fgets(buf, sizeof buf, p)) out += buf;
  pclose(p);
  return trim(out);
}

ProvenanceInfo engine_provenance(int jobs, int threads_per_run) {
  ProvenanceInfo p;
  p.engine_version = SINTER_VERSION;
  p.model_version = SINTER_MODEL_VERSION;
  p.git_describe = git_describe_source();
  p.source_dir = SINTER_SOURCE_DIR;
#if defined(__clang__)
  p.compiler = fmt::format("clang {}", __clang_version__);
#elif defined(__GNUC__)
  p.compiler = fmt::format("g++ {}", __VERSION__);
#endif
#ifdef SINTER_CXX_FLAGS
  p.build_flags = SINTER_CXX_FLAGS;
#else
  // Without the flags from CMake, record what the preprocessor can see.
  std::string f;
#ifdef __OPTIMIZE__
  f += "optimized ";
#else
  f += "-O0 ";
#endif
#ifdef NDEBUG
  f += "-DNDEBUG ";
#endif
#ifdef __FAST_MATH__
  f += "-ffast-math ";
#endif
#ifdef __AVX2__
  f += "avx2 ";
#endif
#ifdef __AVX512F__
  f += "avx512f ";
#endif
#ifdef _OPENMP
  f += fmt::format("openmp-{} ", _OPENMP);
#endif
#ifdef __SANITIZE_ADDRESS__
  f += "asan ";
#endif
  p.build_flags = trim(f);
#endif
  struct utsname u{};
  if (uname(&u) == 0) p.kernel = fmt::format("{} {} {}", u.sysname, u.release, u.machine);
  p.host = host_name();
  std::ifstream cpu("/proc/cpuinfo");
  for (std::string line; std::getline(cpu, line);)
    if (line.rfind("model name", 0) == 0) {
      auto c = line.find(':');
      if (c != std::string::npos) p.cpu_model = trim(line.substr(c + 2));
      break;
    }
  p.cpu_count = static_cast<int>(std::thread::hardware_concurrency());
  p.jobs = jobs;
  p.threads_per_run = threads_per_run;
  p.sqlite_version = sqlite3_libversion();
  return p;
}

}  // namespace sinter::campaign
