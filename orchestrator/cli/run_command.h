// `phevsim run`: one scenario, trace + summary + printed table.
#pragma once

#include <string>
#include <vector>

#include "orchestrator/dds/dds_run.h"

namespace phevsim {

// The command line: args after `phevsim run`. Returns the exit status.
int run_command(const std::vector<std::string>& args);
const char* run_usage();

}  // namespace phevsim
