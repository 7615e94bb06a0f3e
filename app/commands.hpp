#pragma once
#include <CLI/CLI.hpp>

namespace sinter::app {
// Each adds its subcommand(s) with a callback that runs the command (errors: throw; main prints).
void register_simulate(CLI::App& app);  // cmd_simulate.cpp
void register_pack(CLI::App& app);      // cmd_pack.cpp
void register_law(CLI::App& app);       // cmd_law.cpp
void register_campaign(CLI::App& app);  // cmd_campaign.cpp: campaign run/plan/status/verify, query, export, plot
}  // namespace sinter::app
