// `phevsim monitor`: a read-only watcher of every run and farm on a DDS domain
// (docs/dds-interface.md, "Monitor"). It reads the low-rate monitoring topics — the
// logger's MonitorSample of each scenario (at most 10 per second, BEST_EFFORT) and
// each farm's FarmProgress — plus the scenario control and summary topics, on every
// partition unless given one (partition "*"; services/watch.h, the subscription it shares
// with `phevsim dashboard`). It is never a peer anybody waits for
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
#include "plant/common/error.h"
#include "plant/common/units.h"
#include "plant/vehicle.h"
#include "services/dds_security.h"
#include "services/service_common.h"
#include "services/watch.h"

namespace phevsim::services {
namespace {
using Clock = std::chrono::steady_clock;

constexpr int kRefreshPeriod_ms = 250;          // display refresh: a few times per second
constexpr double kOnceDefaultTimeout_s = 30.0;  // --once without --duration: give up after this
// --once prints no earlier than this after joining: the transient-local state of every
// writer already running (farm progress, scenario control) arrives within it on one host.
constexpr int kOnceSettle_ms = 1000;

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

// What the monitor printed of a scenario or farm: a line is printed when it moved.
struct Printed {
  uint64_t seq = 0;
  bool done = false;
  bool final = false;  // a farm's finished line
  std::string counts;  // a farm's counts last printed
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
        watch_(o.domain_id, o.group, o.scenario) {}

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
      watch_.collect(now);
      if (options_.once) {
        if (watch_.anything_seen() && now - start >= std::chrono::milliseconds(kOnceSettle_ms)) {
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
    watch_.collect(Clock::now());
    if (plain_) print_plain(false);
    return 0;
  }

 private:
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
    for (const auto& [key, w] : watch_.scenarios()) {
      const dds::MonitorSample& s = w.last;
      Printed& p = printed_[key];
      if (w.have_sample && (all || s.seq() != p.seq)) {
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
        p.seq = s.seq();
      }
      if (w.done && !p.done) {
        if (w.have_summary) {
          std::printf("monitor: scenario=%s done ok=1 fuel_L=%.6g distance_km=%.6g fuel_L_per_100km=%.6g\n",
                      w.id.c_str(), w.summary.fuel_l(), w.summary.distance_km(), w.summary.fuel_l_per_100km());
        } else {
          std::printf("monitor: scenario=%s partition=%s done ok=%d fuel_g=%.9g\n", w.id.c_str(),
                      w.group.empty() ? "-" : w.group.c_str(), w.ok ? 1 : 0, s.fuel_cumulative_g());
        }
        p.done = true;
      }
    }
    if (options_.scenario.empty()) {
      for (const auto& [key, f] : watch_.farms()) {
        Printed& p = printed_farms_[key];
        if (!all && (p.final || counts_of(f) == p.counts)) continue;
        std::printf("monitor: farm=%s partition=%s done=%u total=%u failed=%u running=%u steps=%" PRIu64 "/%" PRIu64
                    " scenario_steps_per_s=%.0f remaining_s=%.0f finished=%d workers=%s\n",
                    f.farm().c_str(), f.group().size() == 0 ? "-" : f.group().c_str(), f.done(), f.total(), f.failed(),
                    f.running(), f.steps_done(), f.steps_total(), f.scenario_steps_per_s(), f.remaining_s(),
                    f.finished() ? 1 : 0, workers_of(f).c_str());
        p.counts = counts_of(f);
        p.final = f.finished();
      }
    }
    std::fflush(stdout);
  }

  void print_table() {
    double total_rate = 0;
    for (const auto& [key, w] : watch_.scenarios()) total_rate += w.done ? 0 : w.steps_per_s;
    std::printf("\033[H\033[2Jphevsim monitor: domain %d, %s, %zu scenario(s), %zu farm(s), %.0f steps/s in all\n\n",
                options_.domain_id,
                options_.group.empty() ? "every partition" : ("partition " + options_.group).c_str(),
                watch_.scenarios().size(), watch_.farms().size(), total_rate);
    if (!watch_.farms().empty()) {
      std::printf("%-28s %11s %7s %8s %12s %9s  %s\n", "farm", "done/total", "failed", "running", "steps/s", "left s",
                  "workers (busy/lanes)");
      for (const auto& [key, f] : watch_.farms()) {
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
    for (const auto& [key, w] : watch_.scenarios()) {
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
  Watch watch_;
  std::map<std::string, Printed> printed_;
  std::map<std::string, Printed> printed_farms_;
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
