// Validation against the real vehicle (docs/validation.md): independent published
// figures, not outputs of this code.
#include <gtest/gtest.h>

#include <cmath>

#include "orchestrator/core/run_output.h"
#include "support/temp_dir.h"

namespace phevsim {
namespace {

results::RunSummary run(const std::string& scenario) {
  return run_in_process(load_scenario(testing::source_path("orchestrator/data/scenarios/" + scenario)), "");
}

// EPA 2022 Test Car List: charge-sustaining FTP (UDDS) raw lab value 37.7 mpg = 6.24 L/100 km.
TEST(Validation, UddsChargeSustainingFuelWithin15PercentOfEpa) {
  const results::RunSummary s = run("udds_charge_sustaining.pbtxt");
  constexpr double kEpa_L_per_100km = 6.24;
  // corrected to zero net battery energy as the EPA test procedure does (SAE J1711)
  EXPECT_NEAR(s.fuel_soc_corrected_l_per_100km(), kEpa_L_per_100km, 0.15 * kEpa_L_per_100km);
  // charge-sustaining: the SOC ends near where it started
  EXPECT_LT(std::fabs(s.delta_soc_pct()), 3.0);
}

// Mitsubishi: 84-87 km WLTC all-electric range for the 20 kWh car; the paper: about 84 km
// on 80 % of the pack. Range = distance / (delta SOC / 80 %).
TEST(Validation, TwentyKwhAllElectricRangeOn80PercentOfThePack) {
  const results::RunSummary s = run("wltc_ev_20kwh.pbtxt");
  const double range_km = s.distance_km() * 80.0 / s.delta_soc_pct();
  EXPECT_GE(range_km, 75.0);
  EXPECT_LE(range_km, 95.0);
  EXPECT_EQ(s.fuel_l(), 0.0);
  EXPECT_LT(s.speed_error_rms_kmh(), 1.0);
}

}  // namespace
}  // namespace phevsim
