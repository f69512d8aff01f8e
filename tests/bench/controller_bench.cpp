// Per-step cost of the energy managers on WLTC at 0.1 s: the manager's update() alone
// over the Measurements of a recorded run, and the whole plant + manager loop.
// Files are read outside the timing. Also counts heap allocations per update
// (fuzzylite's process() is outside our control; our own code allocates nothing).
// Compare only figures taken in the same run.
#include <benchmark/benchmark.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <string>
#include <vector>

#include "controller/fuzzy_ml.h"
#include "orchestrator/core/config_loader.h"
#include "orchestrator/core/runner.h"

namespace {
std::atomic<uint64_t> g_allocations{0};
}  // namespace

// Counting replacement of the global allocation functions (this binary only). GCC
// cannot see that these new and delete are a matched malloc/free pair.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace phevsim {
namespace {

std::string scenario_path(const char* name) {
  return std::string(PHEVSIM_SOURCE_DIR) + "/orchestrator/data/scenarios/" + name;
}

class Recorder final : public StepObserver {
 public:
  void on_step(const Measurement& m, const Command&, const StepRecord&) override { steps.push_back(m); }
  std::vector<Measurement> steps;
};

// A scenario that cannot be loaded (e.g. no trained forecaster yet) is skipped.
template <typename Body>
void guarded(benchmark::State& state, const char* file, Body body) {
  try {
    const LoadedScenario s = load_scenario(scenario_path(file));
    // Initialised in place: the manager keeps a reference to sim.params.
    Simulation sim = make_simulation(s);
    body(s, sim);
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
  }
}

// update() alone, over the Measurements the real plant produced with this manager.
void BM_ManagerUpdate(benchmark::State& state, const char* file) {
  guarded(state, file, [&](const LoadedScenario& s, Simulation& sim) {
    Recorder recorder;
    const VehicleState initial = sim.state;
    run_steps(sim, s.sampled, {&recorder});
    sim.state = initial;
    uint64_t allocations = 0;
    for (auto _ : state) {
      sim.manager->reset(sim.trip);
      const uint64_t before = g_allocations.load(std::memory_order_relaxed);
      for (const Measurement& m : recorder.steps) benchmark::DoNotOptimize(sim.manager->update(m));
      allocations += g_allocations.load(std::memory_order_relaxed) - before;
    }
    const double steps = static_cast<double>(state.iterations()) * static_cast<double>(recorder.steps.size());
    state.counters["ns_per_step"] =
        benchmark::Counter(steps, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
    state.counters["allocs_per_step"] = static_cast<double>(allocations) / steps;
  });
}
BENCHMARK_CAPTURE(BM_ManagerUpdate, cdcs, "wltc_cdcs.pbtxt")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ManagerUpdate, fuzzy_ml, "wltc_fuzzy_ml.pbtxt")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ManagerUpdate, ecms, "wltc_ecms.pbtxt")->Unit(benchmark::kMillisecond);

// One inference of the shipped fuzzy engine (fuzzylite's process(): 4 inputs, 30
// rules, Mean-of-Maximum over 20 samples) over a sweep of inputs.
void BM_FuzzyInference(benchmark::State& state) {
  FuzzyModeSelector selector(std::string(PHEVSIM_SOURCE_DIR) + "/" + kDefaultFuzzyRulesPath);
  uint64_t allocations = 0, n = 0;
  double x = 0;
  for (auto _ : state) {
    x += 0.37;
    const double w = x - 100.0 * static_cast<int>(x / 100.0);
    const uint64_t before = g_allocations.load(std::memory_order_relaxed);
    benchmark::DoNotOptimize(selector.evaluate(1.3 * w, w, 0.8 * w, 1.5 * w - 50));
    allocations += g_allocations.load(std::memory_order_relaxed) - before;
    ++n;
  }
  state.counters["allocs_per_inference"] = static_cast<double>(allocations) / static_cast<double>(n);
}
BENCHMARK(BM_FuzzyInference);

// The plant and manager loop (no observer), as simulation_bench.cpp does for cdcs.
void BM_ManagerLoop(benchmark::State& state, const char* file) {
  guarded(state, file, [&](const LoadedScenario& s, Simulation& sim) {
    const VehicleState initial = sim.state;
    for (auto _ : state) {
      sim.state = initial;
      run_steps(sim, s.sampled, {});
      benchmark::DoNotOptimize(sim.state.battery.soc_frac);
    }
    state.counters["ns_per_step"] = benchmark::Counter(static_cast<double>(state.iterations() * s.sampled.steps),
                                                       benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  });
}
BENCHMARK_CAPTURE(BM_ManagerLoop, fuzzy_ml, "wltc_fuzzy_ml.pbtxt")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ManagerLoop, ecms, "wltc_ecms.pbtxt")->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace phevsim
