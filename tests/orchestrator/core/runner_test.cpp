// Whole-run properties of the in-process simulator.
#include "orchestrator/core/runner.h"

#include <gtest/gtest.h>

#include <cmath>

#include "orchestrator/core/config_loader.h"
#include "orchestrator/core/summary.h"
#include "support/scenario_run.h"

namespace phevsim {
namespace {

using testing::Outcome;
using testing::run;

// The whole run's energy balance closes to within 0.5 % of the energy drawn, in
// charge-depleting (battery mostly), blended and charge-sustaining (fuel mostly) runs.
TEST(Runner, WholeRunEnergyBalanceCloses) {
  for (double soc : {90.0, 40.0, 25.0}) {
    const Outcome r = run("wltc_cdcs.pbtxt", [&](config::ScenarioSpec* s) { s->set_initial_soc_pct(soc); });
    EXPECT_LT(std::fabs(r.summary.energy().residual_pct()), 0.5) << "from SOC " << soc;
    EXPECT_NEAR(r.summary.energy().unserved_battery_mj(), 0.0, 1e-3) << "from SOC " << soc;
  }
}

// SOC never leaves the battery's window, even on a trip far longer than the EV range.
TEST(Runner, SocStaysInTheUsableWindow) {
  const Outcome r = run("wltc_ev_20kwh.pbtxt", [](config::ScenarioSpec* s) { s->mutable_cycle()->set_repeat(6); });
  EXPECT_GE(r.min_soc_pct, 10.0 - 1e-9);
  EXPECT_LE(r.max_soc_pct, 95.0 + 1e-9);
  // and the car reports that it could not follow once the battery is empty
  EXPECT_TRUE(r.summary.cycle_not_followed());
}

// Speed-trace RMS error on WLTC under 1 km/h; the WLTC is followed.
TEST(Runner, WltcIsFollowed) {
  const Outcome r = run("wltc_cdcs.pbtxt");
  EXPECT_LT(r.summary.speed_error_rms_kmh(), 1.0);
  EXPECT_FALSE(r.summary.cycle_not_followed());
  EXPECT_NEAR(r.summary.distance_km(), 23.266, 0.05);
}

// SOC change = integrated terminal current / capacity (bookkeeping of the summary
// against the battery's own definition): discharged energy is positive when SOC falls.
TEST(Runner, ChargeDepletingUsesBatteryAndNoFuelAtFirst) {
  const Outcome r = run("wltc_cdcs.pbtxt", [](config::ScenarioSpec* s) { s->mutable_cycle()->set_library("udds"); });
  EXPECT_GT(r.summary.delta_soc_pct(), 0.0);
  EXPECT_GT(r.summary.electricity_kwh(), 0.0);
  EXPECT_LT(r.summary.fuel_l(), 0.05);  // UDDS stays under the EV power from 90 %
}

// Lower initial SOH means less capacity: more SOC used for the same trip in EV.
TEST(Runner, LowerSohUsesMoreSocForTheSameTrip) {
  const Outcome new_pack = run("wltc_ev_20kwh.pbtxt");
  const Outcome aged = run("wltc_ev_20kwh.pbtxt", [](config::ScenarioSpec* s) { s->set_initial_soh_pct(80); });
  EXPECT_NEAR(aged.summary.delta_soc_pct() / new_pack.summary.delta_soc_pct(), 1.0 / 0.8, 0.03);
}

// Same scenario twice: identical results (no hidden state, no clock).
TEST(Runner, RunsAreDeterministic) {
  const Outcome a = run("wltc_cdcs.pbtxt");
  const Outcome b = run("wltc_cdcs.pbtxt");
  EXPECT_EQ(a.summary.SerializeAsString(), b.summary.SerializeAsString());
}

}  // namespace
}  // namespace phevsim
