// `phevsim reproduce`: runs the paper's section 5 as a farm
// (orchestrator/data/farms/paper_section5.pbtxt, or the reduced CI farm) and writes
// the reproduction report from its table and traces with
// docs/reproduction/make_report.py (docs/reproduction.md).
#pragma once

#include <string>
#include <vector>

namespace phevsim {

struct ReproduceRequest {
  bool reduced = false;     // the CI farm (paper_section5_reduced.pbtxt)
  std::string out_dir;      // farm results; empty: the farm's output_directory
  std::string report_path;  // empty: docs/reproduction.md (full), OUT/reproduction.md (reduced)
  int workers = 2;
  bool quiet = false;
};

struct ReproduceOutcome {
  size_t done = 0, failed = 0;
  double farm_wall_s = 0, report_wall_s = 0;
  std::string table_path, report_path, figures_dir;
};

// The figures folder of a report: its path without ".md" (docs/reproduction.md ->
// docs/reproduction/), where the markdown's relative image links point.
std::string figures_dir_of(const std::string& report_path);

// Checks that /usr/bin/python3 with matplotlib is there (before anything runs), runs
// the farm with fresh = true, then the report script. Throws Error(kConfig) when
// python3 or matplotlib is missing or an argument is wrong, Error(kRuntime) when the
// report script fails.
ReproduceOutcome run_reproduce(const ReproduceRequest& request);

// Exit status (plant/common/error.h): 0 done, 6 some scenario failed (the report still
// written); throws Error: 2 a bad argument or a missing python3 / matplotlib, 5 the farm
// or the report could not run.
int reproduce_command(const std::vector<std::string>& args);
// Parses the args after `phevsim reproduce` into `request`; false when --help was printed.
bool parse_reproduce_args(const std::vector<std::string>& args, ReproduceRequest* request);

}  // namespace phevsim
