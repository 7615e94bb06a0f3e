// Placeholder so the executable links while this subcommand group is being written.
#include "commands.hpp"
namespace sinter::app {
void register_campaign(CLI::App&) {}
}  // namespace sinter::app
