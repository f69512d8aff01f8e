// `phevsim run`: one scenario, trace + summary + printed table.
#pragma once

#include <string>
#include <vector>

#include "orchestrator/dds/dds_run.h"

namespace phevsim {

// The command line: args after `phevsim run`. Returns the exit status; throws Error
// (exit status 5 when the vehicle could not follow the cycle, after the files are written
// and the table printed).
int run_command(const std::vector<std::string>& args);
// Parses the args after `phevsim run` into `request`; false when --help was printed.
bool parse_run_args(const std::vector<std::string>& args, RunRequest* request);
std::string run_usage();

}  // namespace phevsim
