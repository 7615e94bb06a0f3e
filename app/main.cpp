// The `sinter` command line. Each subcommand group lives in its own file and registers itself.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>

#include "commands.hpp"

int main(int argc, char** argv) {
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
