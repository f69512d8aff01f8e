// ECMS: the choice follows the price of battery energy (the equivalence factor), and
// the factor follows the SOC error against the distance-based reference.
#include "controller/ecms.h"

#include <gtest/gtest.h>

#include "scenario.pb.h"
#include "support/vehicle_files.h"

namespace phevsim {
namespace {

constexpr double kDt_s = 0.1;
constexpr double kKmh = 1 / 3.6;

using Fixture = testing::VehicleAtRest;
Fixture load(double soc_pct) { return testing::vehicle_2019_at_rest(soc_pct); }

Measurement at(const Fixture& f, double speed_kmh, double power_kW, bool engine_on = false) {
  Measurement m;
  const double v = speed_kmh * kKmh;
  m.step = 10;
  m.time_ns = 1000000000;
  m.speed_mps = v;
  m.target_speed_mps = v;
  m.wheel_speed_radps = v / f.params.wheel_radius_m;
  m.wheel_power_demand_W = power_kW * 1e3;
  m.wheel_force_demand_N = v > 0 ? m.wheel_power_demand_W / v : 0;
  m.soc_pct = f.state.battery.soc_frac * 100;
  const BatteryLimits limits = battery_limits(f.params.battery, f.state.battery, kDt_s);
  m.max_discharge_power_W = limits.max_discharge_power_W;
  m.max_charge_power_W = limits.max_charge_power_W;
  m.auxiliary_load_W = f.params.auxiliary_load_W;
  m.engine_on = engine_on;
  return m;
}

// Battery energy almost free: EV whenever EV can meet the demand.
TEST(Ecms, TinyEquivalenceFactorPicksEv) {
  Fixture f = load(60);
  EcmsManager ecms(EcmsParams{}, f.params);
  for (double speed : {20.0, 50.0, 90.0, 120.0}) {
    for (double power : {-20.0, 0.0, 5.0, 20.0, 40.0}) {
      for (bool on : {false, true}) {
        EXPECT_EQ(ecms.best_command(at(f, speed, power, on), 1e-3, kDt_s).mode, Mode::kEv)
            << speed << " km/h " << power << " kW";
      }
    }
  }
}

// Battery energy very dear: the engine runs whenever there is traction to give.
TEST(Ecms, HugeEquivalenceFactorRunsTheEngine) {
  Fixture f = load(60);
  EcmsManager ecms(EcmsParams{}, f.params);
  for (double speed : {20.0, 50.0, 90.0, 120.0}) {
    for (double power : {5.0, 20.0, 40.0}) {
      EXPECT_NE(ecms.best_command(at(f, speed, power), 1e3, kDt_s).mode, Mode::kEv)
          << speed << " km/h " << power << " kW";
    }
  }
}

// Braking at an ordinary price of battery energy: regenerate in EV, no fuel.
TEST(Ecms, BrakingIsEv) {
  Fixture f = load(60);
  EcmsManager ecms(EcmsParams{}, f.params);
  for (double speed : {20.0, 60.0, 110.0}) {
    EXPECT_EQ(ecms.best_command(at(f, speed, -25), 2.5, kDt_s).mode, Mode::kEv) << speed;
  }
}

// Below the reference the factor rises (battery energy dearer), above it falls.
TEST(Ecms, EquivalenceFactorFollowsTheSocError) {
  Fixture f = load(60);
  EcmsParams p;
  p.initial_equivalence_factor = 2.5;
  p.soc_feedback_gain = 10;
  p.final_soc_target_pct = 30;
  EcmsManager ecms(p, f.params);
  TripInfo trip;
  trip.distance_m = 10e3;
  ecms.reset(trip);
  Measurement m = at(f, 50, 10);
  m.step = 0;
  m.time_ns = 0;
  m.soc_pct = 60;
  ecms.update(m);  // the reference starts at the initial SOC: s = s0
  EXPECT_NEAR(ecms.equivalence_factor(), p.initial_equivalence_factor, 1e-12);
  m.step = 10;
  m.time_ns = 1000000000;
  m.distance_m = 5e3;  // half way: reference 45 %
  m.soc_pct = 40;
  ecms.update(m);
  EXPECT_NEAR(ecms.equivalence_factor(), 2.5 + 10 * 0.05, 1e-9);
  m.soc_pct = 50;
  ecms.update(m);
  EXPECT_NEAR(ecms.equivalence_factor(), 2.5 - 10 * 0.05, 1e-9);
}

// Every command ECMS returns is one the plant can deliver within the battery limits.
TEST(Ecms, ChosenCommandsAreFeasible) {
  Fixture f = load(30);
  EcmsManager ecms(EcmsParams{}, f.params);
  PowerSplit split(f.params);
  for (double s : {0.5, 2.5, 5.0}) {
    for (double speed : {15.0, 60.0, 125.0}) {
      for (double power : {-30.0, 0.0, 15.0, 45.0}) {
        const Measurement m = at(f, speed, power);
        EXPECT_TRUE(split.evaluate(m, ecms.best_command(m, s, kDt_s)).within_battery_limits) << s << " " << speed;
      }
    }
  }
}

}  // namespace
}  // namespace phevsim
