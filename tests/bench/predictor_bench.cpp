// Speed of the EV-mode SOC forecaster on the real-time path: one forecast
// (SocPredictor::predict_end_soc_pct, plain loops) and one route-feature query
// (RouteFeatureIndex::features, O(1) prefix sums). Compare only figures of one run.
#include <benchmark/benchmark.h>

#include <string>

#include "controller/soc_predictor.h"
#include "plant/cycles/drive_cycle.h"

namespace phevsim {
namespace {

constexpr uint64_t kStepNs = 100000000;  // 0.1 s

std::string model_path() { return std::string(PHEVSIM_SOURCE_DIR) + "/" + kDefaultSocPredictorPath; }

void BM_PredictEndSoc(benchmark::State& state) {
  const SocPredictor p = SocPredictor::load(model_path());
  const SampledCycle c = sample_cycle(library_cycle("wltc_class3b"), kStepNs);
  const RouteFeatureIndex index(c);
  StateFeatures s;
  s.soc_pct = 80;
  s.auxiliary_load_W = 300;
  PredictorInput x = predictor_input(index.features(0, c.steps), s);
  for (auto _ : state) {
    x[kPredictorSocFeature] += 1e-9;  // a new input each time
    benchmark::DoNotOptimize(p.predict_end_soc_pct(x));
  }
}
BENCHMARK(BM_PredictEndSoc);

// Features of the rest of a 3 x WLTC trip from a moving start step.
void BM_RouteFeatures(benchmark::State& state) {
  const SampledCycle c = sample_cycle(repeat_cycle(library_cycle("wltc_class3b"), 3), kStepNs);
  const RouteFeatureIndex index(c);
  uint64_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(index.features(k, c.steps));
    k = (k + 7919) % c.steps;
  }
}
BENCHMARK(BM_RouteFeatures);

// What a controller pays per forecast: features of the rest of the route + the forecast.
void BM_FeaturesAndForecast(benchmark::State& state) {
  const SocPredictor p = SocPredictor::load(model_path());
  const SampledCycle c = sample_cycle(repeat_cycle(library_cycle("wltc_class3b"), 3), kStepNs);
  const RouteFeatureIndex index(c);
  StateFeatures s;
  s.soc_pct = 80;
  uint64_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(p.predict_end_soc_pct(predictor_input(index.features(k, c.steps), s)));
    k = (k + 7919) % c.steps;
  }
}
BENCHMARK(BM_FeaturesAndForecast);

// Building the index once per trip (allocates; outside the step loop).
void BM_BuildRouteIndex(benchmark::State& state) {
  const SampledCycle c = sample_cycle(library_cycle("wltc_class3b"), kStepNs);
  for (auto _ : state) benchmark::DoNotOptimize(RouteFeatureIndex(c));
}
BENCHMARK(BM_BuildRouteIndex)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace phevsim
