// Speed of the in-process simulator: WLTC at 0.1 s with the baseline controller.
// Reported per simulated step; compare only figures taken in the same run.
#include <benchmark/benchmark.h>

#include <string>

#include "orchestrator/core/config_loader.h"
#include "orchestrator/core/runner.h"
#include "orchestrator/core/summary.h"

namespace phevsim {
namespace {

std::string scenario(const char* name) {
  return std::string(PHEVSIM_SOURCE_DIR) + "/orchestrator/data/scenarios/" + name;
}

// The plant and controller loop alone (no observer).
void BM_WltcSteps(benchmark::State& state, const char* file) {
  const LoadedScenario s = load_scenario(scenario(file));
  Simulation sim = make_simulation(s);  // files are read here, outside the timing
  const VehicleState initial = sim.state;
  for (auto _ : state) {
    sim.state = initial;
    run_steps(sim, s.sampled, {});
    benchmark::DoNotOptimize(sim.state.battery.soc_frac);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(s.sampled.steps));
  state.counters["ns_per_step"] = benchmark::Counter(static_cast<double>(state.iterations() * s.sampled.steps),
                                                     benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK_CAPTURE(BM_WltcSteps, cdcs_from_90pct, "wltc_cdcs.pbtxt")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_WltcSteps, cdcs_charge_sustaining_udds, "udds_charge_sustaining.pbtxt")
    ->Unit(benchmark::kMillisecond);

// With the summary observer, as `phevsim run --no-files` does.
void BM_WltcWithSummary(benchmark::State& state) {
  const LoadedScenario s = load_scenario(scenario("wltc_cdcs.pbtxt"));
  Simulation sim = make_simulation(s);
  const VehicleState initial = sim.state;
  for (auto _ : state) {
    sim.state = initial;
    SummaryBuilder summary("b", "c", "cdcs", 0.1);
    run_steps(sim, s.sampled, {&summary});
    benchmark::DoNotOptimize(summary.finish(sim.params, sim.state));
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(s.sampled.steps));
}
BENCHMARK(BM_WltcWithSummary)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace phevsim

BENCHMARK_MAIN();
