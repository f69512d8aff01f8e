// The step length has one source, the scenario's step_ns (docs/architecture.md rule 3):
// the plant integrates with the sampled cycle's step and the manager is told the same
// step at reset (TripInfo::step_ns). StepRun at steps other than the default 0.1 s, a
// scenario still covers the cycle, closes its energy balance and lands near the
// default-step result: a step taken from anywhere else (an inferred or assumed 0.1 s)
// would put the manager's costs and the plant's integration out of step.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "orchestrator/core/config_loader.h"
#include "orchestrator/core/runner.h"
#include "orchestrator/core/summary.h"
#include "plant/common/units.h"
#include "support/temp_dir.h"

namespace phevsim {
namespace {

constexpr uint64_t kDefaultStep = 100000000;  // 0.1 s
// Discretisation moves the fuel of a charge-sustaining-ish WLTC by a few per cent
// between 0.05 s and 0.2 s steps (the driver's PI and the engine's on/off timing are
// sampled): a wrong dt in the manager's cost (2x or 0.5x) moves it far more.
constexpr double kFuelTolerance = 0.05;
constexpr double kDistanceTolerance = 0.005;
constexpr double kEnergyResidualPct = 0.5;

struct StepRun {
  uint64_t trip_step_ns = 0;
  uint64_t steps = 0;
  results::RunSummary summary;
};

StepRun run_at(const std::string& controller, uint64_t step_ns) {
  LoadedScenario s = load_scenario(testing::source_path("orchestrator/data/scenarios/wltc_fuzzy_ml.pbtxt"));
  s.spec.mutable_controller()->Clear();
  s.spec.mutable_controller()->set_name(controller);
  s.spec.set_initial_soc_pct(30);  // the engine works: fuel to compare
  s.spec.set_step_ns(step_ns);
  s.sampled = sample_cycle(s.cycle, step_ns);
  Simulation sim = make_simulation(s);
  SummaryBuilder summary(s.spec.name(), s.sampled.name, controller,
                         static_cast<double>(step_ns) * units::kSecondsPerNanosecond);
  run_steps(sim, s.sampled, {&summary});
  return StepRun{sim.trip.step_ns, s.sampled.steps, summary.finish(sim.params, sim.state)};
}

class StepLength : public ::testing::TestWithParam<std::string> {};

TEST_P(StepLength, HalfAndDoubleTheDefaultStepAgreeWithTheDefault) {
  const StepRun reference = run_at(GetParam(), kDefaultStep);
  for (uint64_t step_ns : {kDefaultStep / 2, kDefaultStep * 2}) {
    SCOPED_TRACE(step_ns);
    const StepRun r = run_at(GetParam(), step_ns);
    EXPECT_EQ(r.trip_step_ns, step_ns);  // the manager is told the scenario's step
    EXPECT_EQ(r.summary.step_ns(), step_ns);
    EXPECT_EQ(r.steps * step_ns, reference.steps * kDefaultStep);  // same duration
    EXPECT_FALSE(r.summary.cycle_not_followed());
    EXPECT_NEAR(r.summary.distance_km(), reference.summary.distance_km(),
                kDistanceTolerance * reference.summary.distance_km());
    EXPECT_LT(std::fabs(r.summary.energy().residual_pct()), kEnergyResidualPct);
    EXPECT_NEAR(r.summary.fuel_soc_corrected_l_per_100km(), reference.summary.fuel_soc_corrected_l_per_100km(),
                kFuelTolerance * reference.summary.fuel_soc_corrected_l_per_100km());
  }
}

INSTANTIATE_TEST_SUITE_P(Controllers, StepLength, ::testing::Values("cdcs", "ecms", "fuzzy_ml"),
                         [](const ::testing::TestParamInfo<std::string>& info) { return info.param; });

}  // namespace
}  // namespace phevsim
