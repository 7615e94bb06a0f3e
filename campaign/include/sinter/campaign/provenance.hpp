#pragma once
// Where and how a run was computed: build, source tree, host; plus process identity helpers.
#include <optional>
#include <string>

#include "sinter/campaign/store.hpp"

namespace sinter::campaign {

std::string boot_id();    // /proc/sys/kernel/random/boot_id
std::string host_name();
std::optional<long long> process_start_ticks(int pid);  // /proc/<pid>/stat field 22

// `git describe --always --dirty` of SINTER_SOURCE_DIR, taken now (empty if not a git tree).
std::string git_describe_source();

// Everything that does not depend on the run (computed once per engine).
ProvenanceInfo engine_provenance(int jobs, int threads_per_run);

}  // namespace sinter::campaign
