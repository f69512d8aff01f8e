// `phevsim monitor`: a read-only watcher of the scenarios running on a domain and
// partition (docs/dds-interface.md, "Monitor"). It is never a peer anybody waits for
// (its participant is "phevsim-monitor@<group>"; plant and orchestrator wait for
// named peers only) and it never slows the lock-step: it reads StepDone BEST_EFFORT
// (monitor_reader_qos), so a monitor that falls behind loses samples instead of
// holding the plant's writer. Listeners only queue samples (node.h); this loop
// drains the queues and prints a few times per second.
#include <unistd.h>

#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "orchestrator/core/command_line.h"
#include "phevsim_ddsPubSubTypes.h"
#include "plant/common/error.h"
#include "plant/common/units.h"
#include "plant/vehicle.h"
#include "results.pb.h"
#include "services/convert.h"
#include "services/service_common.h"

namespace phevsim::services {
namespace {
using Clock = std::chrono::steady_clock;

constexpr int kRefreshPeriod_ms = 250;          // display refresh: a few times per second
constexpr double kOnceDefaultTimeout_s = 30.0;  // --once without --duration: give up after this

struct MonitorOptions {
  int domain_id = 0;
  std::string group;
  std::string scenario;  // "" = every scenario; else the id, or the id without its ".<pid>" suffix
  bool once = false;
  double duration_s = 0;  // 0 = until SIGINT / SIGTERM
};

std::string monitor_usage() {
  return "usage: phevsim monitor [options]\n"
         "\n"
         "Shows the live state of the scenarios running on a DDS domain and partition:\n"
         "speed, SOC, mode, fuel so far, step and step rate, refreshed 4 times per second.\n"
         "Read-only and best-effort: it never slows the simulation (it may miss steps;\n"
         "`missed` counts them, and fuel so far then sums the steps seen).\n"
         "\n"
         "options:\n"
         "  --scenario ID    only this scenario (its id, or the id without the \".<pid>\"\n"
         "                   that `phevsim run` appends)\n"
         "  --domain N       DDS domain id (default: $PHEVSIM_DDS_DOMAIN, else 0)\n"
         "  --partition P    DDS partition of the services (also --group; `phevsim run`\n"
         "                   uses run-<its pid> unless given --group; default: none)\n"
         "  --once           print one snapshot as plain lines as soon as a step was seen,\n"
         "                   then exit (status 7 if none within --duration, default 30 s)\n"
         "  --duration S     stop after S seconds (wall clock)\n"
         "  -h, --help       this text\n"
         "\n"
         "On a terminal the table is redrawn in place; otherwise (or with --once /\n"
         "--duration) it prints plain lines `monitor: scenario=ID step=K ...` (step K is\n"
         "the state after K steps, the `step` column of trace.csv) and one\n"
         "`monitor: scenario=ID done ...` line per finished scenario.\n"
         "\n" +
         exit_status_lines({ExitStatus::kOk, ExitStatus::kConfig, ExitStatus::kNothingSeen});
}

bool parse_monitor_args(const std::vector<std::string>& args, MonitorOptions* out) {
  std::string domain;
  CLI::App app;
  app.add_option("--domain", domain);
  app.add_option("--partition,--group", out->group);
  app.add_option("--scenario", out->scenario);
  app.add_flag("--once", out->once);
  app.add_option("--duration", out->duration_s)->check(positive_number_of("seconds"));
  if (!parse_command_line(app, args, "monitor", monitor_usage())) return false;
  out->domain_id = resolve_domain_id(domain);
  return true;
}

// What the monitor knows of one scenario.
struct Watched {
  uint64_t steps = 0;  // from its START (0: not seen)
  uint64_t step_ns = 0;
  bool have_step = false;
  uint64_t k1 = 0;  // steps done: the last StepDone seen was of step k1 - 1
  uint64_t time_ns = 0;
  double speed_mps = 0;
  double soc_pct = 0;
  uint8_t mode = 0;
  bool engine_on = false;
  double fuel_g = 0;    // sum of fuel_g over the steps seen, in step order (as trace.csv)
  uint64_t missed = 0;  // steps never seen (best effort)
  uint64_t printed_k1 = 0;
  // step rate over the last refresh
  uint64_t rate_k1 = 0;
  Clock::time_point rate_t;
  double steps_per_s = 0;
  bool done = false;
  bool done_printed = false;
  bool ok = false;
  results::RunSummary summary;
};

class Monitor {
 public:
  explicit Monitor(const MonitorOptions& o)
      : options_(o),
        plain_(o.once || o.duration_s > 0 || !::isatty(STDOUT_FILENO)),
        node_(o.domain_id, "monitor", o.group),
        done_(node_.reader<dds::StepDonePubSubType>(topic::kStepDone, monitor_reader_qos(TopicKind::kLog))),
        control_(node_.reader<dds::ScenarioControlPubSubType>(topic::kScenarioControl,
                                                              monitor_reader_qos(TopicKind::kState))),
        summary_(node_.reader<dds::ScenarioSummaryPubSubType>(topic::kScenarioSummary,
                                                              monitor_reader_qos(TopicKind::kState))) {}

  int watch() {
    const auto start = Clock::now();
    const double limit_s = options_.duration_s > 0 ? options_.duration_s : (options_.once ? kOnceDefaultTimeout_s : 0);
    auto next = start;
    while (!stop_requested()) {
      // A timer, not a wait on the inbox: waking on every sample (thousands per
      // second) would take CPU from the simulation on a small machine.
      next += std::chrono::milliseconds(kRefreshPeriod_ms);
      std::this_thread::sleep_until(next);
      const auto now = Clock::now();
      collect(now);
      if (options_.once) {
        if (any_step()) {
          print_plain(true);
          return exit_code(ExitStatus::kOk);
        }
      } else {
        plain_ ? print_plain(false) : print_table();
      }
      if (limit_s > 0 && std::chrono::duration<double>(now - start).count() >= limit_s) break;
    }
    if (options_.once) {
      std::cerr << "phevsim: monitor: no running scenario seen on domain " << options_.domain_id
                << (options_.group.empty() ? "" : ", partition " + options_.group) << "\n";
      return exit_code(ExitStatus::kNothingSeen);
    }
    collect(Clock::now());
    if (plain_) print_plain(false);
    return 0;
  }

 private:
  bool wanted(const std::string& id) const {
    if (options_.scenario.empty() || id == options_.scenario) return true;
    return id.size() > options_.scenario.size() && id.compare(0, options_.scenario.size(), options_.scenario) == 0 &&
           id[options_.scenario.size()] == '.';
  }
  bool any_step() const {
    for (const auto& [id, w] : watched_) {
      if (w.have_step) return true;
    }
    return false;
  }

  void collect(Clock::time_point now) {
    controls_.clear();
    control_.drain(controls_);
    for (const auto& c : controls_) {
      const std::string id = id_of(c);
      if (!wanted(id)) continue;
      if (c.action() == dds::CONTROL_START) {
        Watched& w = watched_[id];
        w.steps = c.steps();
        w.step_ns = c.step_ns();
      } else if (auto it = watched_.find(id); it != watched_.end()) {  // STOP or ABORT
        if (!it->second.have_step) {
          watched_.erase(it);  // over before this monitor saw it run (transient local history)
        } else if (c.action() == dds::CONTROL_ABORT && !it->second.done) {
          it->second.done = true;
          it->second.ok = false;
        }
      }
    }
    steps_.clear();
    done_.drain(steps_);
    for (const auto& d : steps_) {
      const std::string id = id_of(d);
      if (!wanted(id) || !check_step_done(d).empty()) continue;  // a monitor validates too
      Watched& w = watched_[id];
      if (d.k() < w.k1) {  // the id was started again
        Watched fresh;
        fresh.steps = w.steps;
        fresh.step_ns = w.step_ns;
        w = fresh;
      }
      if (!w.have_step) w.rate_t = now, w.rate_k1 = d.k();
      w.missed += d.k() - w.k1;
      w.have_step = true;
      w.k1 = d.k() + 1;
      w.time_ns = d.time_ns();
      w.speed_mps = d.speed_mps();
      w.soc_pct = d.soc_pct();
      w.mode = d.mode();
      w.engine_on = d.engine_on();
      w.fuel_g += d.fuel_g();
    }
    summaries_.clear();
    summary_.drain(summaries_);
    for (const auto& m : summaries_) {
      const std::string id = id_of(m);
      auto it = watched_.find(id);
      // Only scenarios seen running: the logger's history may hold summaries of older runs.
      if (!wanted(id) || it == watched_.end() || it->second.done) continue;
      it->second.done = true;
      it->second.ok = m.ok() && it->second.summary.ParseFromArray(m.summary_protobuf().data(),
                                                                  static_cast<int>(m.summary_protobuf().size()));
    }
    for (auto& [id, w] : watched_) {
      const double dt_s = std::chrono::duration<double>(now - w.rate_t).count();
      if (!w.have_step || dt_s <= 0) continue;
      w.steps_per_s = static_cast<double>(w.k1 - w.rate_k1) / dt_s;
      w.rate_k1 = w.k1;
      w.rate_t = now;
    }
  }

  // One line per scenario that moved since the last print (all of them when `all`),
  // formatted like trace.csv (%.6g speed, %.9g SOC and fuel) so lines compare with it.
  void print_plain(bool all) {
    for (auto& [id, w] : watched_) {
      if (w.have_step && (all || w.k1 != w.printed_k1)) {
        std::printf("monitor: scenario=%s step=%" PRIu64 " steps=%" PRIu64 " time_s=%" PRIu64 ".%09" PRIu64
                    " speed_kmh=%.6g soc_pct=%.9g mode=%s engine_on=%d fuel_g=%.9g steps_per_s=%.0f missed=%" PRIu64
                    "\n",
                    id.c_str(), w.k1, w.steps, w.time_ns / units::kWholeNanosecondsPerSecond,
                    w.time_ns % units::kWholeNanosecondsPerSecond, w.speed_mps * units::kKmhPerMps, w.soc_pct,
                    mode_name(static_cast<Mode>(w.mode)), w.engine_on ? 1 : 0, w.fuel_g, w.steps_per_s, w.missed);
        w.printed_k1 = w.k1;
      }
      if (w.done && !w.done_printed) {
        std::printf("monitor: scenario=%s done ok=%d fuel_L=%.6g distance_km=%.6g fuel_L_per_100km=%.6g\n", id.c_str(),
                    w.ok ? 1 : 0, w.summary.fuel_l(), w.summary.distance_km(), w.summary.fuel_l_per_100km());
        w.done_printed = true;
      }
    }
    std::fflush(stdout);
  }

  void print_table() {
    double total_rate = 0;
    for (const auto& [id, w] : watched_) total_rate += w.done ? 0 : w.steps_per_s;
    std::printf("\033[H\033[2Jphevsim monitor: domain %d%s, %zu scenario(s), %.0f steps/s in all\n\n",
                options_.domain_id, options_.group.empty() ? "" : (", partition " + options_.group).c_str(),
                watched_.size(), total_rate);
    std::printf("%-32s %15s %9s %8s %8s %9s %9s %7s\n", "scenario", "step", "speed", "SOC", "mode", "fuel", "steps/s",
                "missed");
    std::printf("%-32s %15s %9s %8s %8s %9s %9s %7s\n", "", "", "km/h", "%", "", "g", "", "");
    for (const auto& [id, w] : watched_) {
      char step[32];
      std::snprintf(step, sizeof step, "%" PRIu64 "/%" PRIu64, w.k1, w.steps);
      std::printf("%-32.32s %15s %9.1f %8.2f %8s %9.1f %9.0f %7" PRIu64 "%s\n", id.c_str(), step,
                  w.speed_mps * units::kKmhPerMps, w.soc_pct, w.have_step ? mode_name(static_cast<Mode>(w.mode)) : "-",
                  w.fuel_g, w.done ? 0.0 : w.steps_per_s, w.missed, w.done ? (w.ok ? "  done" : "  FAILED") : "");
    }
    std::fflush(stdout);
  }

  MonitorOptions options_;
  bool plain_;
  Node node_;
  Reader<dds::StepDone>& done_;
  Reader<dds::ScenarioControl>& control_;
  Reader<dds::ScenarioSummary>& summary_;
  std::map<std::string, Watched> watched_;
  std::vector<dds::StepDone> steps_;
  std::vector<dds::ScenarioControl> controls_;
  std::vector<dds::ScenarioSummary> summaries_;
};

}  // namespace

int monitor_main(const std::vector<std::string>& args) {
  MonitorOptions options;
  if (!parse_monitor_args(args, &options)) return 0;
  install_stop_signal_handlers();
  Monitor monitor(options);
  return monitor.watch();
}

}  // namespace phevsim::services
