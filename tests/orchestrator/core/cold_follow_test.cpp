// Every controller follows the trace in the cold (issue 11, item 5): at -10 degC the
// battery's power limits shrink (a heater's 3 kW load on top), and a controller must
// choose a mode that the cold battery and the engine can deliver. Reduced WLTC: its low
// phase (0-589 s, to rest) and then the hilly TSDC trip (grade up to 5 %).
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "orchestrator/core/config_loader.h"
#include "orchestrator/core/runner.h"
#include "orchestrator/core/summary.h"
#include "support/temp_dir.h"

namespace phevsim {
namespace {

constexpr double kColdAmbient_C = -10;
constexpr double kHeaterLoad_W = 3000;
constexpr double kWltcLowPhaseEnd_s = 589;  // the trace is at rest there
// The follow tolerance of the summary (summary.cpp): 2 km/h for more than 1 s.
constexpr double kFollowTolerance_kmh = 2.0;

DriveCycle low_phase_then_hills() {
  const DriveCycle wltc = library_cycle("wltc_class3b");
  const DriveCycle hills = library_cycle("tsdc_trip42648_grade");
  DriveCycle c;
  c.name = "wltc_low_then_tsdc";
  for (std::size_t i = 0; i < wltc.time_s.size() && wltc.time_s[i] <= kWltcLowPhaseEnd_s; ++i) {
    c.time_s.push_back(wltc.time_s[i]);
    c.speed_mps.push_back(wltc.speed_mps[i]);
    c.grade_frac.push_back(wltc.grade_frac[i]);
  }
  const double offset_s = c.time_s.back() + 1.0;
  for (std::size_t i = 0; i < hills.time_s.size(); ++i) {
    c.time_s.push_back(hills.time_s[i] + offset_s);
    c.speed_mps.push_back(hills.speed_mps[i]);
    c.grade_frac.push_back(hills.grade_frac[i]);
  }
  return c;
}

results::RunSummary run_cold(const std::string& vehicle, const std::string& controller, double soc_pct) {
  LoadedScenario s = load_scenario(testing::source_path("orchestrator/data/scenarios/wltc_cdcs.pbtxt"));
  s.spec.set_ambient_temperature_c(kColdAmbient_C);
  s.spec.set_auxiliary_load_w(kHeaterLoad_W);
  s.spec.set_initial_soc_pct(soc_pct);
  s.spec.mutable_controller()->set_name(controller);
  s.spec.set_vehicle_file(testing::source_path("plant/data/vehicles/" + vehicle));
  s.vehicle_path = s.spec.vehicle_file();
  load_config_file(s.vehicle_path, &s.vehicle);
  if (controller == "fuzzy_ml")
    s.spec.mutable_controller()->mutable_fuzzy_ml()->set_model_file(s.vehicle.soc_forecaster_file());
  s.cycle = low_phase_then_hills();
  s.sampled = sample_cycle(s.cycle, s.spec.step_ns());
  Simulation sim = make_simulation(s);
  SummaryBuilder summary(s.spec.name(), s.sampled.name, controller, s.spec.step_ns() * 1e-9);
  run_steps(sim, s.sampled, {&summary});
  return summary.finish(sim.params, sim.state);
}

struct Case {
  std::string vehicle, controller;
  double soc_pct;
};

// Low start (blended, the engine is needed and the cold battery is weakest near its
// floor) for the engine-using controllers; EV from a full battery. Both vehicles.
TEST(ColdFollow, EveryControllerFollowsWltcAndHillsAtMinus10) {
  std::vector<Case> cases;
  for (const char* v : {"outlander_phev_2019.pbtxt", "outlander_phev_20kwh.pbtxt"}) {
    for (const char* c : {"cdcs", "ecms", "fuzzy_ml"}) cases.push_back({v, c, 15});
    cases.push_back({v, "ev", 90});
  }
  cases.push_back({"outlander_phev_2019.pbtxt", "dp", 20});
  for (const Case& c : cases) {
    const results::RunSummary s = run_cold(c.vehicle, c.controller, c.soc_pct);
    EXPECT_FALSE(s.cycle_not_followed()) << c.vehicle << " " << c.controller << ": max speed error "
                                         << s.speed_error_max_kmh() << " km/h";
    EXPECT_LT(s.speed_error_max_kmh(), kFollowTolerance_kmh) << c.vehicle << " " << c.controller;
  }
}

}  // namespace
}  // namespace phevsim
