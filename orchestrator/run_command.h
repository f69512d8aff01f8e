// `phevsim run`: one scenario, trace + summary + printed table.
#pragma once

#include <string>
#include <vector>

#include "results.pb.h"

namespace phevsim {

struct RunRequest {
  std::string scenario_path;
  std::string out_dir;  // empty: the scenario's output.directory
  bool write_files = true;
  bool quiet = false;
};

// Loads, runs in process and writes `trace.csv` and `summary.json` into the output
// folder (atomically, only after the run succeeded). Throws Error.
results::RunSummary run_scenario(const RunRequest& request);

// The command line: args after `phevsim run`. Returns the exit status.
int run_command(const std::vector<std::string>& args);
const char* run_usage();

// Creates a folder and its parents; throws Error(kIo).
void make_directories(const std::string& path);

}  // namespace phevsim
