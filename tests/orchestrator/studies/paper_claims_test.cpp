// The paper's section 5 and 6 claims, checked on our model with short in-process runs
// (the same scenarios as orchestrator/data/farms/paper_section5.pbtxt: the 20 kWh car,
// fuzzy_ml, 0.1 s step). Where our model disagrees with a claim, the test asserts what
// the model does and the comment says so; docs/reproduction.md says why the paper
// differs. Nothing here compares with a number the code produced earlier.
#include <gtest/gtest.h>

#include <map>
#include <string>
#include <vector>

#include "orchestrator/core/config_loader.h"
#include "orchestrator/core/runner.h"
#include "orchestrator/core/summary.h"
#include "plant/common/units.h"
#include "support/temp_dir.h"

namespace phevsim {
namespace {

using phevsim::testing::source_path;

constexpr const char* kPaperCar = "plant/data/vehicles/outlander_phev_20kwh.pbtxt";
constexpr const char* kCar2019 = "plant/data/vehicles/outlander_phev_2019.pbtxt";
constexpr const char* kWltc = "wltc_class3b";
// The paper's constant-speed runs: 600 s from rest.
constexpr double kConstantSpeedDuration_s = 600;
// The start where the paper is silent (its WLTC reference), and the SOH experiment's.
constexpr double kPaperStartSoc_pct = 90;
constexpr double kSohStartSoc_pct = 50;
// Two runs "give the same" figure within this share (only losses that depend on the SOC
// differ between EV runs from different starts).
constexpr double kSameWithin = 0.02;

struct Case {
  std::string vehicle = kPaperCar;
  std::string library = kWltc;  // empty: constant speed
  double speed_kmh = 0;
  double soc_pct = kPaperStartSoc_pct;
  double soh_pct = 100;
  std::string controller = "fuzzy_ml";
};

results::RunSummary run(const Case& r) {
  config::ScenarioSpec spec;
  spec.set_name("paper_claims");
  spec.set_vehicle_file(source_path(r.vehicle));
  if (r.library.empty()) {
    spec.mutable_cycle()->mutable_constant_speed()->set_speed_kmh(r.speed_kmh);
    spec.mutable_cycle()->mutable_constant_speed()->set_duration_s(kConstantSpeedDuration_s);
  } else {
    spec.mutable_cycle()->set_library(r.library);
  }
  spec.set_initial_soc_pct(r.soc_pct);
  spec.set_initial_soh_pct(r.soh_pct);
  spec.mutable_controller()->set_name(r.controller);
  validate_config("paper_claims", "", &spec);
  LoadedScenario s = load_scenario_spec(spec, "paper_claims");
  Simulation sim = make_simulation(s);
  SummaryBuilder summary(s.spec.name(), s.sampled.name, r.controller, s.spec.step_ns() * units::kSecondsPerNanosecond);
  run_steps(sim, s.sampled, {&summary});
  return summary.finish(sim.params, sim.state);
}

// "Increasing speed leads to higher fuel consumption" (Figure 6). The paper's combined
// figure (FC_total) rises with speed in our model too: road load per km grows with v².
// The paper's dip at 140 km/h (5.643 below 6.26 at 120) is its controller spending
// battery there; it is not asserted.
TEST(PaperClaims, CombinedFuelRisesWithConstantSpeed) {
  std::vector<results::RunSummary> runs;
  for (double speed : {20.0, 60.0, 100.0, 140.0}) {
    Case r;
    r.library.clear();
    r.speed_kmh = speed;
    runs.push_back(run(r));
  }
  for (size_t i = 1; i < runs.size(); ++i) {
    EXPECT_GT(runs[i].total_gasoline_equivalent_l_per_100km(), runs[i - 1].total_gasoline_equivalent_l_per_100km())
        << "speed step " << i;
    EXPECT_GT(runs[i].delta_soc_pct(), runs[i - 1].delta_soc_pct()) << "speed step " << i;
  }
  // "The ICE remains inactive below 100 km/h": so in our model, from 90 % (EV all along).
  EXPECT_EQ(runs[0].fuel_l(), 0.0);
  EXPECT_EQ(runs[1].fuel_l(), 0.0);
  // Our model disagrees on the sign at speed: from 90 % the battery lasts the 600 s, so
  // fuzzy_ml discharges at every speed (the paper charges by 1.98 % at 120 km/h).
  for (const auto& s : runs) EXPECT_GT(s.delta_soc_pct(), 0.0);
}

// "Higher initial charge levels ... reducing fuel consumption" (Figure 9). Our model
// disagrees in part on the paper's 90 / 70 / 50 % WLTC: the 20 kWh battery lasts one WLTC
// from 90 and 70 % by far, and from 50 % by only about 3.5 points above the 25 % target
// (~5 kWh against ~4.3 kWh needed). From 90 and 70 % fuzzy_ml drives in EV and the totals
// are the same; from 50 % its plan sees the reserve within the forecast's error and runs
// the engine at the last motorway peak, so the total is no lower there (the paper's
// direction). The claim holds clearly once the battery is short.
TEST(PaperClaims, HigherInitialSocGivesLessFuelOnlyWhenTheBatteryIsShort) {
  std::map<double, results::RunSummary> paper_starts;
  for (double soc : {90.0, 70.0, 50.0}) {
    Case r;
    r.soc_pct = soc;
    paper_starts[soc] = run(r);
  }
  const double total90 = paper_starts[90].total_gasoline_equivalent_l_per_100km();
  for (double soc : {90.0, 70.0}) {
    const results::RunSummary& s = paper_starts[soc];
    EXPECT_LT(s.fuel_l_per_100km(), 0.1) << soc;
    EXPECT_NEAR(s.total_gasoline_equivalent_l_per_100km(), total90, kSameWithin * total90) << soc;
  }
  EXPECT_GE(paper_starts[50].total_gasoline_equivalent_l_per_100km(), total90 * (1 - kSameWithin));
  double previous_fuel = -1;
  for (double soc : {45.0, 35.0, 30.0}) {  // falling: each run burns more
    Case r;
    r.soc_pct = soc;
    const results::RunSummary s = run(r);
    EXPECT_GT(s.fuel_l_per_100km(), previous_fuel) << soc;
    previous_fuel = s.fuel_l_per_100km();
  }
  EXPECT_GT(previous_fuel, 1.0);  // from 30 % the engine does real work
}

// "Higher SOH facilitated extended use of EV mode, reducing total fuel consumption"
// and "a noticeable increase in FC_elect" (Figures 12-13): on WLTC from 50 %, where a
// smaller battery runs short, our model agrees on all three.
TEST(PaperClaims, HigherSohGivesLessTotalFuelMoreElectricityAndLongerEvOnWltc) {
  std::vector<results::RunSummary> runs;
  for (double soh : {80.0, 90.0, 100.0}) {
    Case r;
    r.soc_pct = kSohStartSoc_pct;
    r.soh_pct = soh;
    runs.push_back(run(r));
  }
  for (size_t i = 1; i < runs.size(); ++i) {
    EXPECT_LT(runs[i].total_gasoline_equivalent_l_per_100km(), runs[i - 1].total_gasoline_equivalent_l_per_100km())
        << "SOH step " << i;
    EXPECT_LE(runs[i].fuel_l(), runs[i - 1].fuel_l()) << "SOH step " << i;
    EXPECT_GT(runs[i].electricity_gasoline_equivalent_l_per_100km(),
              runs[i - 1].electricity_gasoline_equivalent_l_per_100km())
        << "SOH step " << i;
    EXPECT_GE(runs[i].time_ev_s(), runs[i - 1].time_ev_s()) << "SOH step " << i;
  }
  EXPECT_GT(runs.back().time_ev_s(), runs.front().time_ev_s());
}

// "Shorter, slower cycles (Tehran 2 and 6) ... lower fuel consumption" (Figure 11,
// section 6). Our model from 90 %: the 20 kWh battery lasts every Tehran route, so next
// to no gasoline is burnt and FC_total is the electricity per km. It agrees for Tehran 6
// against the faster, longer routes 1 and 4; it disagrees for Tehran 2: crawling at
// 7.9 km/h, the auxiliary load over ~40 min per 10 km costs more per km than the
// road load saves, so Tehran 2 uses more per km than Tehran 6.
TEST(PaperClaims, TehranCyclesFuelPerKmFollowsRoadLoadAndAuxiliaries) {
  std::map<std::string, results::RunSummary> by_cycle;
  for (const char* cycle : {"tehran_1", "tehran_2", "tehran_4", "tehran_6"}) {
    Case r;
    r.library = cycle;
    by_cycle[cycle] = run(r);
  }
  // EV but for an engine start or two at a power peak (grams of fuel).
  for (auto& [cycle, s] : by_cycle) EXPECT_LT(s.fuel_l_per_100km(), 0.1) << cycle << ": EV from 90 %";
  const auto fc = [&](const char* c) { return by_cycle[c].total_gasoline_equivalent_l_per_100km(); };
  EXPECT_LT(fc("tehran_6"), fc("tehran_1"));
  EXPECT_LT(fc("tehran_6"), fc("tehran_4"));
  EXPECT_GT(fc("tehran_2"), fc("tehran_6"));
  // The paper's ΔSOC claim ("higher average speeds, larger SOC changes") holds as
  // "longer routes, larger SOC changes" in EV: Tehran 4 (35.8 km) > Tehran 1 > Tehran 2.
  EXPECT_GT(by_cycle["tehran_4"].delta_soc_pct(), by_cycle["tehran_1"].delta_soc_pct());
  EXPECT_GT(by_cycle["tehran_1"].delta_soc_pct(), by_cycle["tehran_2"].delta_soc_pct());
}

// "Compared to the base controller" (abstract: -20 % on WLTC). Where it holds in our
// model (docs/energy-management.md, 2019 car, SOC-corrected fuel): from 90 % fuzzy_ml
// is at least as good (it drives the trip in EV; cdcs starts the engine for peaks);
// from 30 % (charge-sustaining from the start) it is clearly better; from 50 % (a trip
// just longer than the range) the plan makes it better too (before issue 11 it started
// the engine earlier than the thermostat and was worse).
TEST(PaperClaims, FuzzyMlAgainstTheBaseControllerOnWltc) {
  const auto corrected = [](double soc, const char* controller) {
    Case r;
    r.vehicle = kCar2019;
    r.soc_pct = soc;
    r.controller = controller;
    return run(r).fuel_soc_corrected_l_per_100km();
  };
  EXPECT_LE(corrected(90, "fuzzy_ml"), corrected(90, "cdcs"));
  const double cs_fuzzy = corrected(30, "fuzzy_ml"), cs_cdcs = corrected(30, "cdcs");
  EXPECT_LT(cs_fuzzy, 0.95 * cs_cdcs) << "charge-sustaining from 30 %: fuzzy_ml at least 5 % better";
  EXPECT_LT(corrected(50, "fuzzy_ml"), corrected(50, "cdcs")) << "from 50 %: the plan beats the thermostat";
  // On the paper's car from 90 % (both EV but for cdcs' peaks) the gasoline-equivalent
  // total is no worse either; the paper's -20 % needs a base controller that runs the
  // engine on this trip, which ours does not.
  Case fz, cd;
  cd.controller = "cdcs";
  EXPECT_LE(run(fz).total_gasoline_equivalent_l_per_100km(), run(cd).total_gasoline_equivalent_l_per_100km());
}

}  // namespace
}  // namespace phevsim
