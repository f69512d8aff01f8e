// What the plant, controller and logger services share: the command line, the stop
// signals, status reports with a rate limit, and the scenario ids.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "phevsim_dds.h"
#include "services/node.h"

namespace CLI {
class App;
}  // namespace CLI

namespace phevsim::services {

struct ServiceOptions {
  int domain_id = 0;
  std::string group;     // DDS partition ("" = default partition)
  bool verbose = false;  // info-level log on stderr (default: warnings and errors)
};

// Parses `[--domain N] [--group NAME] [--verbose]` for `phevsim ROLE`; throws
// Error(kConfig) on anything else. Returns false when --help was printed.
bool parse_service_args(const std::vector<std::string>& args, const char* role, ServiceOptions* out);
std::string service_usage();
// The options every service takes, for a command that adds its own (`phevsim worker`):
// declares them on `app` (the domain as text into `domain`), then, once parsed,
// apply_service_options resolves the domain and sets the log level and pattern of `role`.
void add_service_options(CLI::App& app, ServiceOptions* out, std::string* domain);
void apply_service_options(const std::string& domain, const char* role, ServiceOptions* out);

// SIGINT / SIGTERM set a flag the service loop polls (Fast DDS installs no handler;
// a clean exit removes the participant's shared-memory segments); the process then
// ends within 5 s whatever the teardown does. A service started by a phevsim process
// (orchestrator/dds/dds_children.h) finds the parent's pid in kParentPidEnv and stops
// as well when that parent is gone.
void install_stop_signal_handlers();
bool stop_requested();
constexpr const char* kParentPidEnv = "PHEVSIM_PARENT_PID";

// Whole milliseconds of the steady clock since t (for the waiting loops' timeouts).
int64_t ms_since(std::chrono::steady_clock::time_point t);

// How often a waiting loop looks at the stop flag when nothing arrives.
constexpr int kPollPeriod_ms = 100;
// Rejected samples reported per scenario (the rest are only counted).
constexpr uint32_t kMaxRejectReports = 20;

// When a scenario's MonitorSample is due: after its first and last step and at most
// kMonitorSampleRate_Hz times per second in between (wall time: watchers are people).
class MonitorPacer {
 public:
  // True when a sample is due now; then seq() is that sample's number.
  bool due(bool last) {
    const auto now = std::chrono::steady_clock::now();
    const auto period = std::chrono::duration<double>(1.0 / kMonitorSampleRate_Hz);
    if (seq_ > 0 && !last && now - last_ < period) return false;
    last_ = now;
    ++seq_;
    return true;
  }
  uint64_t seq() const { return seq_; }

 private:
  uint64_t seq_ = 0;
  std::chrono::steady_clock::time_point last_;
};

// Publishes ServiceStatus samples of one role and logs them.
class StatusReporter {
 public:
  StatusReporter(Writer<dds::ServiceStatus>& writer, dds::ServiceRole role, const char* role_name);
  void report(const std::string& scenario_id, uint64_t k, dds::ServiceState state, const std::string& detail);
  // A rejected sample: logged and published for the first kMaxRejectReports of a scenario.
  void reject(const std::string& scenario_id, uint64_t k, const std::string& what);
  // Frees the writer's instance of a finished scenario.
  void forget(const std::string& scenario_id);

 private:
  Writer<dds::ServiceStatus>& writer_;
  dds::ServiceRole role_;
  const char* role_name_;
  dds::ServiceStatus sample_;
  std::map<std::string, uint32_t> rejects_;
};

// Frees a keyed writer's instance of a finished scenario (instances are bounded by
// kMaxScenarios).
template <typename T>
void forget_instance(Writer<T>& writer, const std::string& scenario_id) {
  T key;
  key.scenario_id(scenario_id);
  writer.entity->unregister_instance(&key, eprosima::fastrtps::rtps::InstanceHandle_t());
}

// Entry points of `phevsim plant`, `phevsim controller`, `phevsim logger`: serve
// until SIGINT / SIGTERM. Return the exit status.
int plant_main(const std::vector<std::string>& args);
int controller_main(const std::vector<std::string>& args);
int logger_main(const std::vector<std::string>& args);
// `phevsim monitor`: the read-only live view (services/monitor_service.cpp); until
// SIGINT / SIGTERM, --duration or, with --once, the first snapshot.
int monitor_main(const std::vector<std::string>& args);
// `phevsim worker`: hosts many farm scenarios (services/worker_service.cpp).
int worker_main(const std::vector<std::string>& args);

}  // namespace phevsim::services
