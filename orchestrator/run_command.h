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
  // true: plant and controller in this process (the library default, used by tests);
  // false: over DDS (the command line's default), see orchestrator/dds_run.h.
  bool in_process = true;
  bool attach = false;  // over DDS: use services already running instead of starting them
  std::string domain;   // DDS domain id ("" = $PHEVSIM_DDS_DOMAIN, else 0)
  std::string group;    // DDS partition ("" = embedded: run-<pid>; attach: the default partition)
};

// Loads, runs (in process or over DDS) and writes `trace.csv` and `summary.json` into the output
// folder (atomically, only after the run succeeded). Throws Error.
results::RunSummary run_scenario(const RunRequest& request);

// The command line: args after `phevsim run`. Returns the exit status.
int run_command(const std::vector<std::string>& args);
const char* run_usage();

// Creates a folder and its parents; throws Error(kIo).
void make_directories(const std::string& path);
// `path` made absolute against the working directory and normalised ("a/./b/.." -> "a").
std::string absolute_normal_path(const std::string& path);

}  // namespace phevsim
