// `phevsim monitor`: a read-only watcher of every run and farm on a DDS domain
// (docs/dds-interface.md, "Monitor"). It reads the low-rate monitoring topics — the
// logger's MonitorSample of each scenario (at most 10 per second, BEST_EFFORT) and
// each farm's FarmProgress — plus the scenario control and summary topics, on every
// partition unless given one (partition "*"). It is never a peer anybody waits for
// (its participant is "phevsim-monitor@<partition>"; plant and orchestrator wait for
// named peers only) and it reads nothing at the step rate, so watching costs the
// simulation nothing measurable. Listeners only queue samples (node.h); this loop
// drains the queues and prints a few times per second.
#include <unistd.h>

#include <chrono>
#include <cinttypes>
#include <cmath>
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
#include "services/dds_security.h"
#include "services/service_common.h"

namespace phevsim::services {
namespace {
using Clock = std::chrono::steady_clock;

constexpr int kRefreshPeriod_ms = 250;          // display refresh: a few times per second
constexpr double kOnceDefaultTimeout_s = 30.0;  // --once without --duration: give up after this
// --once prints no earlier than this after joining: the transient-local state of every
// writer already running (farm progress, scenario control) arrives within it on one host.
constexpr int kOnceSettle_ms = 1000;
constexpr const char* kEveryPartition = "*";  // DDS partition wildcard: every partition, the default one too

struct MonitorOptions {
  int domain_id = 0;
  std::string group;     // "" = every partition
  std::string scenario;  // "" = every scenario; else the id, or the id without its ".<pid>" suffix
  bool once = false;
  double duration_s = 0;  // 0 = until SIGINT / SIGTERM
};

std::string monitor_usage() {
  return "usage: phevsim monitor [options]\n"
         "\n"
         "Shows the live state of every run and farm on a DDS domain: for each scenario\n"
         "the step, speed and target, SOC (and the controller's SOC forecast where it is\n"
         "logged), mode, engine and battery power, fuel so far and step rate; for each\n"
         "farm its scenarios done / failed / running, each worker's load, scenario-steps\n"
         "per second and the time left. Refreshed 4 times per second. Read-only and\n"
         "cheap: it reads the low-rate monitoring topics (10 samples per second per\n"
         "scenario), never the step topics; `missed` counts the samples of those it\n"
         "should have seen since it joined and did not.\n"
         "\n"
         "options:\n"
         "  --scenario ID    only this scenario (its id, or the id without the \".<pid>\"\n"
         "                   that `phevsim run` appends)\n"
         "  --domain N       DDS domain id (default: $PHEVSIM_DDS_DOMAIN, else 0)\n"
         "  --partition P    only this DDS partition (also --group; default: every\n"
         "                   partition: `phevsim run` uses run-<pid>, a farm with local\n"
         "                   workers farm-<pid>)\n"
         "  --once           print one snapshot as plain lines as soon as a scenario or\n"
         "                   farm was seen, then exit (status 7 if none within\n"
         "                   --duration, default 30 s)\n"
         "  --duration S     stop after S seconds (wall clock)\n" +
         std::string(kSecurityOptionHelp) +
         "  -h, --help       this text\n"
         "\n"
         "On a terminal the tables are redrawn in place; otherwise (or with --once /\n"
         "--duration) it prints plain lines `monitor: scenario=ID step=K ...` (step K is\n"
         "the state after K steps, the `step` column of trace.csv), one\n"
         "`monitor: scenario=ID done ...` line per finished scenario and\n"
         "`monitor: farm=NAME.PID ...` lines for farms.\n"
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
  add_security_option(app);
  if (!parse_command_line(app, args, "monitor", monitor_usage())) return false;
  out->domain_id = resolve_domain_id(domain);
  return true;
}

// What the monitor knows of one scenario (keyed by partition and id: farms in
// different partitions reuse ids s1, s2, ...).
struct Watched {
  std::string id;
  std::string group;
  bool started = false;  // seen on scenario_control (a `phevsim run` scenario): it ends with its summary
  dds::MonitorSample last;
  bool have_sample = false;
  uint64_t first_k = 0;  // the step of the first sample seen: earlier steps were before we joined
  uint64_t missed = 0;   // samples published since the first one seen and never seen
  uint64_t printed_seq = 0;
  // step rate over the last refresh
  uint64_t rate_k = 0;
  Clock::time_point rate_t;
  double steps_per_s = 0;
  bool done = false;
  bool done_printed = false;
  bool ok = false;
  bool have_summary = false;
  results::RunSummary summary;
};

struct WatchedFarm {
  dds::FarmProgress last;
  bool printed_final = false;
  std::string printed;  // the counts last printed: a line is printed when they change
};

// What a farm line reports that can change (the rate changes every sample).
std::string counts_of(const dds::FarmProgress& f) {
  return std::to_string(f.done()) + "/" + std::to_string(f.failed()) + "/" + std::to_string(f.running()) + "/" +
         std::to_string(f.steps_done()) + "/" + (f.finished() ? "1" : "0");
}

std::string kw(double power_W) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", power_W / units::kWattsPerKw);
  return b;
}

class Monitor {
 public:
  explicit Monitor(const MonitorOptions& o)
      : options_(o),
        plain_(o.once || o.duration_s > 0 || !::isatty(STDOUT_FILENO)),
        node_(o.domain_id, "monitor", o.group.empty() ? kEveryPartition : o.group),
        samples_(
            node_.reader<dds::MonitorSamplePubSubType>(topic::kMonitorSample, monitor_reader_qos(TopicKind::kMonitor))),
        farms_(node_.reader<dds::FarmProgressPubSubType>(topic::kFarmProgress, monitor_reader_qos(TopicKind::kState))),
        control_(node_.reader<dds::ScenarioControlPubSubType>(topic::kScenarioControl,
                                                              monitor_reader_qos(TopicKind::kState))),
        summary_(node_.reader<dds::ScenarioSummaryPubSubType>(topic::kScenarioSummary,
                                                              monitor_reader_qos(TopicKind::kState))) {}

  int watch() {
    const auto start = Clock::now();
    const double limit_s = options_.duration_s > 0 ? options_.duration_s : (options_.once ? kOnceDefaultTimeout_s : 0);
    auto next = start;
    while (!stop_requested()) {
      // A timer, not a wait on the inbox: the monitor wakes 4 times per second whatever
      // the traffic.
      next += std::chrono::milliseconds(kRefreshPeriod_ms);
      std::this_thread::sleep_until(next);
      const auto now = Clock::now();
      collect(now);
      if (options_.once) {
        if (anything_seen() && now - start >= std::chrono::milliseconds(kOnceSettle_ms)) {
          print_plain(true);
          return exit_code(ExitStatus::kOk);
        }
      } else {
        plain_ ? print_plain(false) : print_table();
      }
      if (limit_s > 0 && std::chrono::duration<double>(now - start).count() >= limit_s) break;
    }
    if (options_.once) {
      std::cerr << "phevsim: monitor: no running scenario or farm seen on domain " << options_.domain_id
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
  bool anything_seen() const {
    for (const auto& [key, w] : watched_) {
      if (w.have_sample) return true;
    }
    return options_.scenario.empty() && !farms_seen_.empty();
  }
  static std::string key_of(const std::string& group, const std::string& id) { return group + "\n" + id; }

  // Scenario control and summaries carry no partition: they apply to the scenarios of
  // that id that were started by control (`phevsim run`; farm scenarios end with their
  // last sample).
  template <typename F>
  void for_started(const std::string& id, F f) {
    for (auto& [key, w] : watched_) {
      if (w.id == id && w.started) f(w);
    }
  }

  void collect(Clock::time_point now) {
    controls_.clear();
    control_.drain(controls_);
    for (const auto& c : controls_) {
      const std::string id = id_of(c);
      if (!wanted(id)) continue;
      if (c.action() == dds::CONTROL_START) {
        started_ids_[id] = true;
        for (auto& [key, w] : watched_) {
          if (w.id == id) w.started = true;
        }
      } else if (c.action() == dds::CONTROL_ABORT) {
        for_started(id, [](Watched& w) {
          if (!w.done) w.done = true, w.ok = false;
        });
      }
    }
    samples_in_.clear();
    samples_.drain(samples_in_);
    for (const auto& s : samples_in_) {
      const std::string id = id_of(s);
      if (!wanted(id)) continue;
      Watched& w = watched_[key_of(s.group().to_string(), id)];
      if (w.have_sample && s.seq() <= w.last.seq()) w = Watched();  // the id was started again
      if (!w.have_sample) {
        w.id = id;
        w.group = s.group().to_string();
        w.started = started_ids_.count(id) > 0;
        w.first_k = s.seq() == 1 ? 0 : s.k();  // seq 1 is after the first step: nothing came before
        w.rate_t = now;
        w.rate_k = s.k();
      } else {
        w.missed += s.seq() - w.last.seq() - 1;
      }
      w.have_sample = true;
      w.last = s;
      if (!w.started && s.k() == s.steps()) w.done = true, w.ok = true;  // a farm scenario's last step
    }
    summaries_.clear();
    summary_.drain(summaries_);
    for (const auto& m : summaries_) {
      const std::string id = id_of(m);
      if (!wanted(id)) continue;
      // Only scenarios seen running: the logger's history may hold summaries of older runs.
      for_started(id, [&](Watched& w) {
        if (!w.have_sample || w.done) return;
        w.done = true;
        w.have_summary = m.ok() && w.summary.ParseFromArray(m.summary_protobuf().data(),
                                                            static_cast<int>(m.summary_protobuf().size()));
        w.ok = w.have_summary;
      });
    }
    farms_in_.clear();
    farms_.drain(farms_in_);
    for (const auto& f : farms_in_) farms_seen_[key_of(f.group().to_string(), f.farm().to_string())].last = f;
    for (auto& [key, w] : watched_) {
      const double dt_s = std::chrono::duration<double>(now - w.rate_t).count();
      if (!w.have_sample || dt_s <= 0) continue;
      w.steps_per_s = static_cast<double>(w.last.k() - w.rate_k) / dt_s;
      w.rate_k = w.last.k();
      w.rate_t = now;
    }
  }

  static std::string workers_of(const dds::FarmProgress& f) {
    std::string out;
    for (const auto& l : f.workers()) {
      if (!out.empty()) out += ",";
      out += l.worker().to_string() + ":" + std::to_string(l.busy()) + "/" + std::to_string(l.lanes());
    }
    return out.empty() ? "-" : out;
  }

  // One line per scenario that moved since the last print (all of them when `all`),
  // formatted like trace.csv (%.6g speed, %.9g SOC and fuel) so lines compare with it.
  void print_plain(bool all) {
    for (auto& [key, w] : watched_) {
      const dds::MonitorSample& s = w.last;
      if (w.have_sample && (all || s.seq() != w.printed_seq)) {
        std::printf("monitor: scenario=%s partition=%s step=%" PRIu64 " steps=%" PRIu64 " time_s=%" PRIu64 ".%09" PRIu64
                    " speed_kmh=%.6g target_kmh=%.6g soc_pct=%.9g soc_forecast_pct=%.6g mode=%s engine_on=%d"
                    " engine_kW=%s battery_kW=%s fuel_g=%.9g steps_per_s=%.0f since_step=%" PRIu64 " missed=%" PRIu64
                    "\n",
                    w.id.c_str(), w.group.empty() ? "-" : w.group.c_str(), s.k(), s.steps(),
                    s.time_ns() / units::kWholeNanosecondsPerSecond, s.time_ns() % units::kWholeNanosecondsPerSecond,
                    s.speed_mps() * units::kKmhPerMps, s.target_speed_mps() * units::kKmhPerMps, s.soc_pct(),
                    s.soc_forecast_pct(), mode_name(static_cast<Mode>(s.mode())), s.engine_on() ? 1 : 0,
                    kw(s.engine_power_W()).c_str(), kw(s.battery_power_W()).c_str(), s.fuel_cumulative_g(),
                    w.steps_per_s, w.first_k, w.missed);
        w.printed_seq = s.seq();
      }
      if (w.done && !w.done_printed) {
        if (w.have_summary) {
          std::printf("monitor: scenario=%s done ok=1 fuel_L=%.6g distance_km=%.6g fuel_L_per_100km=%.6g\n",
                      w.id.c_str(), w.summary.fuel_l(), w.summary.distance_km(), w.summary.fuel_l_per_100km());
        } else {
          std::printf("monitor: scenario=%s partition=%s done ok=%d fuel_g=%.9g\n", w.id.c_str(),
                      w.group.empty() ? "-" : w.group.c_str(), w.ok ? 1 : 0, s.fuel_cumulative_g());
        }
        w.done_printed = true;
      }
    }
    if (options_.scenario.empty()) {
      for (auto& [key, farm] : farms_seen_) {
        const dds::FarmProgress& f = farm.last;
        if (!all && (farm.printed_final || counts_of(f) == farm.printed)) continue;
        std::printf("monitor: farm=%s partition=%s done=%u total=%u failed=%u running=%u steps=%" PRIu64 "/%" PRIu64
                    " scenario_steps_per_s=%.0f remaining_s=%.0f finished=%d workers=%s\n",
                    f.farm().c_str(), f.group().size() == 0 ? "-" : f.group().c_str(), f.done(), f.total(), f.failed(),
                    f.running(), f.steps_done(), f.steps_total(), f.scenario_steps_per_s(), f.remaining_s(),
                    f.finished() ? 1 : 0, workers_of(f).c_str());
        farm.printed = counts_of(f);
        farm.printed_final = f.finished();
      }
    }
    std::fflush(stdout);
  }

  void print_table() {
    double total_rate = 0;
    for (const auto& [key, w] : watched_) total_rate += w.done ? 0 : w.steps_per_s;
    std::printf("\033[H\033[2Jphevsim monitor: domain %d, %s, %zu scenario(s), %zu farm(s), %.0f steps/s in all\n\n",
                options_.domain_id,
                options_.group.empty() ? "every partition" : ("partition " + options_.group).c_str(), watched_.size(),
                farms_seen_.size(), total_rate);
    if (!farms_seen_.empty()) {
      std::printf("%-28s %11s %7s %8s %12s %9s  %s\n", "farm", "done/total", "failed", "running", "steps/s", "left s",
                  "workers (busy/lanes)");
      for (const auto& [key, farm] : farms_seen_) {
        const dds::FarmProgress& f = farm.last;
        char done[32];
        std::snprintf(done, sizeof done, "%u/%u", f.done(), f.total());
        std::printf("%-28.28s %11s %7u %8u %12.0f %9.0f  %s%s\n", f.farm().c_str(), done, f.failed(), f.running(),
                    f.scenario_steps_per_s(), f.remaining_s(), workers_of(f).c_str(), f.finished() ? "  finished" : "");
      }
      std::printf("\n");
    }
    std::printf("%-24s %-14s %13s %7s %7s %7s %7s %8s %7s %7s %8s %7s %6s\n", "scenario", "partition", "step", "speed",
                "target", "SOC", "fcast", "mode", "engine", "battery", "fuel", "steps/s", "missed");
    std::printf("%-24s %-14s %13s %7s %7s %7s %7s %8s %7s %7s %8s %7s %6s\n", "", "", "", "km/h", "km/h", "%", "%", "",
                "kW", "kW", "g", "", "");
    for (const auto& [key, w] : watched_) {
      const dds::MonitorSample& s = w.last;
      char step[32];
      std::snprintf(step, sizeof step, "%" PRIu64 "/%" PRIu64, s.k(), s.steps());
      std::printf("%-24.24s %-14.14s %13s %7.1f %7.1f %7.2f %7.2f %8s %7s %7s %8.1f %7.0f %6" PRIu64 "%s\n",
                  w.id.c_str(), w.group.empty() ? "-" : w.group.c_str(), step, s.speed_mps() * units::kKmhPerMps,
                  s.target_speed_mps() * units::kKmhPerMps, s.soc_pct(), s.soc_forecast_pct(),
                  w.have_sample ? mode_name(static_cast<Mode>(s.mode())) : "-", kw(s.engine_power_W()).c_str(),
                  kw(s.battery_power_W()).c_str(), s.fuel_cumulative_g(), w.done ? 0.0 : w.steps_per_s, w.missed,
                  w.done ? (w.ok ? "  done" : "  FAILED") : "");
    }
    std::fflush(stdout);
  }

  MonitorOptions options_;
  bool plain_;
  Node node_;
  Reader<dds::MonitorSample>& samples_;
  Reader<dds::FarmProgress>& farms_;
  Reader<dds::ScenarioControl>& control_;
  Reader<dds::ScenarioSummary>& summary_;
  std::map<std::string, Watched> watched_;
  std::map<std::string, WatchedFarm> farms_seen_;
  std::map<std::string, bool> started_ids_;
  std::vector<dds::MonitorSample> samples_in_;
  std::vector<dds::FarmProgress> farms_in_;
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
