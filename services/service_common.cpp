#include "services/service_common.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <iostream>

#include "orchestrator/core/command_line.h"
#include "plant/common/error.h"
#include "services/dds_security.h"

namespace phevsim::services {
namespace {
volatile std::sig_atomic_t g_stop = 0;
pid_t g_parent = 0;  // the process this one must not outlive (kParentPidEnv), 0: none
// Stopping never takes longer than this: Fast DDS' participant teardown was seen to
// hang for ever (a heartbeat thread spinning) in a worker whose farm was killed; the
// alarm's default action ends the process (its shared memory is collected by the
// next phevsim process, shm_cleanup.h).
constexpr unsigned kStopGrace_s = 5;
void on_stop_signal(int) {
  g_stop = 1;
  ::alarm(kStopGrace_s);
}
}  // namespace

std::string service_usage() {
  return std::string(
             "options:\n"
             "  --domain N      DDS domain id (default: $PHEVSIM_DDS_DOMAIN, else 0)\n"
             "  --group NAME    DDS partition shared with the orchestrator (default: none)\n"
             "  --verbose       log every scenario started and stopped\n" +
             std::string(kSecurityOptionHelp) +
             "Serves any number of scenarios (keyed by scenario id) until SIGINT or SIGTERM.\n"
             "Traffic stays on this host (shared memory and UDP on 127.0.0.1) unless\n"
             "$PHEVSIM_DDS_XML names a Fast DDS profiles file (see deploy/).\n"
             "\n") +
         exit_status_lines({ExitStatus::kOk, ExitStatus::kConfig, ExitStatus::kRunFailed});
}

void add_service_options(CLI::App& app, ServiceOptions* out, std::string* domain) {
  app.add_option("--domain", *domain);
  app.add_option("--group", out->group);
  app.add_flag("--verbose", out->verbose);
  add_security_option(app);
}

void apply_service_options(const std::string& domain, const char* role, ServiceOptions* out) {
  out->domain_id = resolve_domain_id(domain);
  spdlog::set_level(out->verbose ? spdlog::level::info : spdlog::level::warn);
  spdlog::set_pattern(std::string("[%H:%M:%S.%e] [") + role + " " + std::to_string(::getpid()) + "] [%l] %v");
}

bool parse_service_args(const std::vector<std::string>& args, const char* role, ServiceOptions* out) {
  std::string domain;
  CLI::App app;
  add_service_options(app, out, &domain);
  if (!parse_command_line(app, args, role,
                          "usage: phevsim " + std::string(role) + " [options]\n\n" + service_usage())) {
    return false;
  }
  apply_service_options(domain, role, out);
  return true;
}

void install_stop_signal_handlers() {
  struct sigaction action {};
  action.sa_handler = on_stop_signal;
  sigemptyset(&action.sa_mask);
  ::sigaction(SIGINT, &action, nullptr);
  ::sigaction(SIGTERM, &action, nullptr);
  if (const char* parent = std::getenv(kParentPidEnv); parent != nullptr && *parent != '\0') {
    g_parent = static_cast<pid_t>(std::strtol(parent, nullptr, 10));
  }
}

bool stop_requested() {
  // Liveliness of the parent besides its PR_SET_PDEATHSIG (which follows the thread
  // that forked, not the process): re-parented means the parent is gone.
  if (g_stop == 0 && g_parent > 0 && ::getppid() != g_parent) on_stop_signal(SIGTERM);
  return g_stop != 0;
}

int64_t ms_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - t).count();
}

StatusReporter::StatusReporter(Writer<dds::ServiceStatus>& writer, dds::ServiceRole role, const char* role_name)
    : writer_(writer), role_(role), role_name_(role_name) {}

void StatusReporter::report(const std::string& scenario_id, uint64_t k, dds::ServiceState state,
                            const std::string& detail) {
  sample_.scenario_id(scenario_id);
  sample_.role(role_);
  sample_.k(k);
  sample_.state(state);
  sample_.pid(static_cast<int32_t>(::getpid()));
  sample_.detail(detail.substr(0, dds::kDetailMaxLength));
  if (!writer_.write(sample_)) spdlog::error("cannot publish the status of {}", scenario_id);
  if (state == dds::STATE_FAILED) spdlog::error("{}: {}", scenario_id, detail);
}

void StatusReporter::reject(const std::string& scenario_id, uint64_t k, const std::string& what) {
  const uint32_t n = ++rejects_[scenario_id];
  if (n > kMaxRejectReports) return;
  const std::string detail = std::string(role_name_) + " rejected " + what +
                             (n == kMaxRejectReports ? " (further rejections not reported)" : "");
  spdlog::warn("{} (scenario '{}', step {})", detail, scenario_id, k);
  report(scenario_id, k, dds::STATE_REJECTED, detail);
}

void StatusReporter::forget(const std::string& scenario_id) {
  rejects_.erase(scenario_id);
  for (auto role : {role_}) {
    dds::ServiceStatus key;
    key.scenario_id(scenario_id);
    key.role(role);
    writer_.entity->unregister_instance(&key, eprosima::fastrtps::rtps::InstanceHandle_t());
  }
}

}  // namespace phevsim::services
