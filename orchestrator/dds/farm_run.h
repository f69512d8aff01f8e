// The farm's clock and scheduler over DDS (docs/farms.md): finds workers by their
// WorkerStatus, hands each scenario to a worker lane (LaneAssignment), steps every
// worker's lanes in lock step by batches of steps (FarmTick -> WorkerReport), and
// takes each scenario's result from the logger (ScenarioSummary) once its files
// are written. A lost worker's unfinished scenarios run again elsewhere.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "results.pb.h"
#include "scenario.pb.h"

namespace phevsim {
namespace services {
class ContentStore;
}

struct FarmJob {
  std::string id;                    // DDS key, unique in the farm, <= 63 characters
  const config::ScenarioSpec* spec;  // as shipped (services::bundle_scenario); outlives the run
  std::string output_dir;            // absolute
  uint64_t steps = 0;
};

struct FarmResult {
  bool ok = false;  // false: failed, `reason` says why
  std::string reason;
  uint32_t attempts = 0;     // 1 unless a worker was lost while running it
  std::string workers;       // the workers that ran it, ';'-separated, last one last
  bool has_summary = false;  // the logger's summary (also for a cycle not followed)
  results::RunSummary summary;
};

struct FarmProgress {
  size_t total = 0, done = 0, failed = 0, running = 0;
  uint64_t steps_total = 0, steps_done = 0;
  double elapsed_s = 0;
  double steps_per_s = 0;  // scenario-steps per second of this run
  size_t workers = 0;
};

struct FarmRunOptions {
  int domain_id = 0;
  std::string group;  // DDS partition shared with the logger and the workers
  std::string name;   // the farm's name: watchers see "<name>.<pid>" (FarmProgress topic)
  // Tells this farm and its logger apart from other farms on the group (the logger
  // runs with `--farm TAG`; services::farm_role). Job ids end with ".TAG".
  std::string tag;
  bool write_files = true;
  // The workers log their own lanes (`phevsim worker --log-lanes`, local workers): no
  // logger; a worker's summary is the result, and a worker lost before a finished
  // scenario's summary arrived runs it again.
  bool workers_log = false;
  uint32_t steps_per_exchange = 100;
  size_t min_workers = 1;  // scheduling starts once this many workers are usable
  // For workers this process started: "" while `worker` runs, else how it ended.
  std::function<std::string(const std::string& worker)> local_worker_lost;
  // "" while the logger runs (embedded), else how it ended.
  std::function<std::string()> logger_lost;
  // Called once per scenario, in completion order, from the scheduler's thread.
  std::function<void(size_t job, const FarmResult&)> on_result;
  // Every kProgressPeriod_ms (the FarmProgress topic for watchers is written as often).
  std::function<void(const FarmProgress&)> progress;
  int worker_wait_ms = 60000;    // no usable worker for this long while scenarios wait
  int stall_timeout_ms = 30000;  // a worker that answers no tick for this long is lost
  uint32_t max_attempts = 3;
  // Holds every file the jobs name (bundle_scenario); the farm answers workers' requests
  // for them from it. Not null; outlives the run.
  const services::ContentStore* content = nullptr;
};
constexpr int kProgressPeriod_ms = 250;

// Runs every job; returns when each has a result, with the seconds from the first
// assignment to the last result (the farm's stepping time, start-up excluded). Throws Error(kRuntime) when the
// logger is lost or no worker appears, or on SIGINT / SIGTERM (results already
// given to on_result stay valid).
double run_farm(const std::vector<FarmJob>& jobs, const FarmRunOptions& options);

}  // namespace phevsim
