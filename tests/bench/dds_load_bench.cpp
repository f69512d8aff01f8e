// Load over DDS (docs/dds-interface.md, "Load"): S scenarios stepped side by side in
// one orchestrator run through one set of services (plant, controller, logger as
// child processes), in scenario-steps per second for all of them together; and the
// same with monitors (`phevsim monitor`) watching. Compare only figures taken in
// the same run (docs/architecture.md §6).
#include <benchmark/benchmark.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "orchestrator/core/config_loader.h"
#include "orchestrator/dds/dds_children.h"
#include "orchestrator/dds/dds_run.h"

namespace phevsim {
namespace {
using Clock = std::chrono::steady_clock;

constexpr int kLoadDomainBase = 150;  // 150..199: the benchmarks' domains, away from the tests'
constexpr int kLoadDomainSpan = 50;
constexpr int kScenarioDuration_s = 150;  // per scenario, 1500 steps of 0.1 s
constexpr int kSpeed_kmh = 60;

int load_domain() { return kLoadDomainBase + ::getpid() % kLoadDomainSpan; }

// Starts `phevsim monitor` children (stdout to /dev/null) and stops them at the end.
class Monitors {
 public:
  Monitors(int n, int domain, const std::string& group) {
    for (int i = 0; i < n; ++i) {
      const pid_t pid = ::fork();
      if (pid == 0) {
        std::freopen("/dev/null", "w", stdout);
        const std::string d = std::to_string(domain);
        ::execl(PHEVSIM_BINARY, PHEVSIM_BINARY, "monitor", "--domain", d.c_str(), "--partition", group.c_str(),
                static_cast<char*>(nullptr));
        ::_exit(127);
      }
      pids_.push_back(pid);
    }
  }
  ~Monitors() {
    for (pid_t p : pids_) ::kill(p, SIGTERM);
    for (pid_t p : pids_) ::waitpid(p, nullptr, 0);
  }

 private:
  std::vector<pid_t> pids_;
};

// Scenario-steps per second of `scenarios` scenarios from the first step to the
// last summary (service start-up and READY excluded).
struct FarmRate {
  double scenario_steps_per_s = 0;
  double elapsed_s = 0;
};
FarmRate farm_rate(int scenarios, int monitors) {
  const std::string dir = "/tmp/phevsim-load-bench-" + std::to_string(::getpid());
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/const.pbtxt";
  std::ofstream(path) << "name: \"const\"\nvehicle_file: \"" << PHEVSIM_SOURCE_DIR
                      << "/plant/data/vehicles/outlander_phev_2019.pbtxt\"\ncycle { constant_speed { speed_kmh: "
                      << kSpeed_kmh << " duration_s: " << kScenarioDuration_s
                      << " } }\ninitial_soc_pct: 30\ncontroller { name: \"cdcs\" }\n";
  const LoadedScenario s = load_scenario(path);
  std::vector<DdsJob> jobs;
  for (int i = 0; i < scenarios; ++i) {
    DdsJob job;
    job.scenario_id = "load" + std::to_string(i);
    job.scenario_path = path;
    job.output_dir = dir + "/" + job.scenario_id;
    job.steps = s.sampled.steps;
    job.step_ns = s.sampled.step_ns;
    jobs.push_back(job);
  }
  DdsRunOptions options;
  options.domain_id = load_domain();
  options.group =
      "load-bench-" + std::to_string(::getpid()) + "-" + std::to_string(scenarios) + "-" + std::to_string(monitors);
  Clock::time_point first;
  options.progress_every = 1;
  options.progress = [&](uint64_t k) {
    if (k == 1) first = Clock::now();
  };
  FarmRate rate;
  {
    Monitors watching(monitors, options.domain_id, options.group);
    ServiceProcesses children(options.domain_id, options.group, PHEVSIM_BINARY);
    options.check_services = [&] { return children.lost(); };
    run_over_dds(jobs, options);
    rate.elapsed_s = std::chrono::duration<double>(Clock::now() - first).count();
    rate.scenario_steps_per_s =
        static_cast<double>(scenarios) * static_cast<double>(s.sampled.steps - 1) / rate.elapsed_s;
  }
  std::filesystem::remove_all(dir);
  return rate;
}

void BM_DdsScenarioFarm(benchmark::State& state) {
  const int scenarios = static_cast<int>(state.range(0));
  const int monitors = static_cast<int>(state.range(1));
  for (auto _ : state) {
    const FarmRate rate = farm_rate(scenarios, monitors);
    state.SetIterationTime(rate.elapsed_s);
    state.counters["scenario_steps_per_s"] = rate.scenario_steps_per_s;
  }
}
BENCHMARK(BM_DdsScenarioFarm)
    ->ArgNames({"scenarios", "monitors"})
    ->Args({1, 0})
    ->Args({16, 0})
    ->Args({16, 1})
    ->Args({16, 8})
    ->Args({1, 0})
    ->Args({16, 0})
    ->Iterations(1)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace phevsim
