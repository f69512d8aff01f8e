// Whole runs of the energy managers beyond the baseline (fuzzy_ml, ecms) with the
// real plant: the cycle is followed, energy is conserved, the SOC stays in the
// battery's window, and the managers behave as their design says over a trip.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <functional>

#include "controller/soc_predictor.h"
#include "orchestrator/core/config_loader.h"
#include "orchestrator/core/runner.h"
#include "orchestrator/core/summary.h"
#include "support/scenario_run.h"

namespace phevsim {
namespace {

using testing::Outcome;
using testing::run;

bool model_shipped() { return static_cast<bool>(std::ifstream(default_soc_predictor_path())); }

void expect_sound(const Outcome& r, const std::string& what) {
  EXPECT_LT(r.summary.speed_error_rms_kmh(), 1.0) << what;
  EXPECT_FALSE(r.summary.cycle_not_followed()) << what;
  EXPECT_LT(std::fabs(r.summary.energy().residual_pct()), 0.5) << what;
  EXPECT_NEAR(r.summary.energy().unserved_battery_mj(), 0.0, 1e-3) << what;
  EXPECT_GE(r.min_soc_pct, 10.0 - 1e-9) << what;  // the 2019 car's battery window
  EXPECT_LE(r.max_soc_pct, 95.0 + 1e-9) << what;
  EXPECT_GE(r.summary.final_soc_pct(), 10.0) << what;
  EXPECT_LE(r.summary.final_soc_pct(), 95.0) << what;
}

TEST(EnergyManagement, EcmsFollowsWltcAndConservesEnergy) {
  for (double soc : {90.0, 50.0, 25.0}) {
    const Outcome r = run("wltc_ecms.pbtxt", [&](config::ScenarioSpec* s) { s->set_initial_soc_pct(soc); });
    expect_sound(r, "ecms from " + std::to_string(soc));
  }
}

TEST(EnergyManagement, FuzzyMlFollowsWltcAndConservesEnergy) {
  if (!model_shipped()) GTEST_SKIP() << "no trained forecaster at " << default_soc_predictor_path();
  for (double soc : {90.0, 50.0, 25.0}) {
    const Outcome r = run("wltc_fuzzy_ml.pbtxt", [&](config::ScenarioSpec* s) { s->set_initial_soc_pct(soc); });
    expect_sound(r, "fuzzy_ml from " + std::to_string(soc));
  }
}

// Route not known: the forecaster works from the recent past and the declared
// distance; the run is as sound.
TEST(EnergyManagement, FuzzyMlWithoutRouteIsSound) {
  if (!model_shipped()) GTEST_SKIP() << "no trained forecaster";
  const Outcome r = run("wltc_fuzzy_ml.pbtxt", [](config::ScenarioSpec* s) {
    s->mutable_controller()->mutable_fuzzy_ml()->set_route_known(false);
    s->mutable_controller()->mutable_fuzzy_ml()->set_declared_trip_distance_km(23.3);
  });
  expect_sound(r, "fuzzy_ml without route");
}

// A trip three times the EV range: the battery is not emptied before the end (the
// blended depletion keeps SOC above the battery floor) and the car follows the cycle.
TEST(EnergyManagement, LongTripKeepsTheBatteryInItsWindow) {
  if (!model_shipped()) GTEST_SKIP() << "no trained forecaster";
  for (const char* file : {"wltc_fuzzy_ml.pbtxt", "wltc_ecms.pbtxt"}) {
    const Outcome r = run(file, [](config::ScenarioSpec* s) { s->mutable_cycle()->set_repeat(4); });
    expect_sound(r, file);
    EXPECT_GT(r.summary.time_ev_s(), 0.0) << file;
    EXPECT_GT(r.summary.fuel_l(), 0.0) << file;
  }
}

// The dwell time limits engine starts: a longer dwell never starts the engine more.
TEST(EnergyManagement, LongerDwellMeansNoMoreEngineStarts) {
  if (!model_shipped()) GTEST_SKIP() << "no trained forecaster";
  auto starts = [](double dwell_s) {
    return run("wltc_fuzzy_ml.pbtxt",
               [&](config::ScenarioSpec* s) {
                 s->set_initial_soc_pct(30);
                 s->mutable_controller()->mutable_fuzzy_ml()->set_min_mode_dwell_s(dwell_s);
               })
        .summary.engine_starts();
  };
  EXPECT_LE(starts(20), starts(0));
}

}  // namespace
}  // namespace phevsim
