// The orchestrator over DDS: owns simulation time and grants every scenario windows of
// steps (time-advance grants), which plant and controller step in lock step between
// them, reported to the logger and the orchestrator in batches (docs/dds-interface.md).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "orchestrator/core/config_loader.h"
#include "results.pb.h"

namespace phevsim {

// One scenario of `phevsim run`.
struct RunRequest {
  std::string scenario_path;
  std::string out_dir;  // empty: the scenario's output.directory
  bool write_files = true;
  bool quiet = false;  // no progress bar on a terminal
  // true: plant and controller in this process (the library default, used by tests);
  // false: over DDS (the command line's default).
  bool in_process = true;
  bool attach = false;  // over DDS: use services already running instead of starting them
  std::string domain;   // DDS domain id ("" = $PHEVSIM_DDS_DOMAIN, else 0)
  std::string group;    // DDS partition ("" = embedded: run-<pid>; attach: the default partition)
};

// Loads, runs (in process or over DDS) and writes `trace.csv` and `summary.json` into the
// output folder (atomically, only after the run succeeded). Throws Error.
results::RunSummary run_scenario(const RunRequest& request);

// One scenario of a DDS run.
struct DdsJob {
  std::string scenario_id;    // DDS key, at most 63 characters, unique among running scenarios
  std::string scenario_path;  // absolute: the services load it themselves
  std::string output_dir;     // absolute; used when write_files
  bool write_files = true;
  uint64_t steps = 0;
  uint64_t step_ns = 0;
  // Steps per time-advance grant and per step batch (the scenario's dds_window_steps).
  uint32_t window_steps = config::ScenarioSpec::default_instance().dds_window_steps();
};

struct DdsRunOptions {
  int domain_id = 0;
  std::string group;  // DDS partition shared with the services
  // Looked at every kServiceCheckPeriod_ms while the run goes on: "" while the
  // services live, else what was lost (the embedded children's watch). Empty for
  // attached services: then the orchestrator also waits (<= 2 s) until the services
  // acknowledged the final STOP / ABORT, since they outlive the run.
  std::function<std::string()> check_services;
  // Called with the steps done of the first job every `progress_every` steps.
  std::function<void(uint64_t)> progress;
  uint64_t progress_every = 0;
  int ready_timeout_ms = 30000;  // START -> READY of every service
  int stall_timeout_ms = 10000;  // no step and no summary for this long: a service hangs
};
constexpr int kServiceCheckPeriod_ms = 50;

// Runs the jobs side by side, each in lock step between plant and controller, and returns their summaries (from
// the logger) in the jobs' order. Throws Error(kRuntime) naming the service that
// was lost, failed or timed out, Error(kIo) when the logger could not write.
std::vector<results::RunSummary> run_over_dds(const std::vector<DdsJob>& jobs, const DdsRunOptions& options);

// `phevsim run` without --in-process: the loaded scenario over DDS, with the services
// started as children (embedded) or already running (request.attach).
results::RunSummary run_scenario_dds(const RunRequest& request, const LoadedScenario& scenario,
                                     const std::function<void(uint64_t)>& progress, uint64_t progress_every);

}  // namespace phevsim
