// The `sinter` command line. Each subcommand group lives in its own file and registers itself.
#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdio>
#include <exception>

#include "commands.hpp"

int main(int argc, char** argv) {
  // Over `ulimit -f`, a write then fails with EFBIG and gets a clear message, instead of the
  // process dying of SIGXFSZ half-way.
  std::signal(SIGXFSZ, SIG_IGN);
  CLI::App app{"sinter: DEM solid-state sintering and parameter-study engine"};
  app.require_subcommand(1);
  sinter::app::register_simulate(app);
  sinter::app::register_pack(app);
  sinter::app::register_law(app);
  sinter::app::register_campaign(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sinter: error: %s\n", e.what());
    return 2;
  }
  return 0;
}
