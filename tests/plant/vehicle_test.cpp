// Vehicle-level physics properties: coast-down, road load at constant speed, the
// driver following a trace, and the per-step energy bookkeeping.
#include "plant/vehicle.h"

#include <google/protobuf/text_format.h>
#include <gtest/gtest.h>

#include <cmath>

#include "plant/common/units.h"
#include "scenario.pb.h"
#include "support/vehicle_files.h"
#include "vehicle.pb.h"

namespace phevsim {
namespace {

constexpr uint64_t kStep_ns = 100000000;

struct Fixture {
  config::VehicleSpec spec;
  config::ScenarioSpec scenario;
  VehicleParams params;
};

Fixture load(double payload_kg = 0, double soc_pct = 80) {
  Fixture f;
  f.spec = testing::load_vehicle_spec("outlander_phev_2019.pbtxt");
  f.scenario.set_payload_kg(payload_kg);
  f.scenario.set_initial_soc_pct(soc_pct);
  f.params = make_vehicle_params(f.spec, testing::vehicle_dir(), f.scenario);
  return f;
}

Measurement coasting(const VehicleParams& p, const VehicleState& s) {
  Measurement m;
  m.speed_mps = s.speed_mps;
  m.wheel_force_demand_N = 0;
  m.wheel_speed_radps = s.speed_mps / p.wheel_radius_m;
  m.max_discharge_power_W = 1e6;
  m.max_charge_power_W = 1e6;
  return m;
}

// Coasting in neutral (EV, no torque, no brakes) decelerates by (F0 + F1 v + F2 v^2) / m_eq
// at the coast-down test mass: the EPA coefficients of the vehicle file.
TEST(Vehicle, CoastDownDecelerationMatchesTheCoefficients) {
  Fixture f = load();
  const auto& cd = f.spec.road_load().coast_down();
  f.scenario.set_payload_kg(cd.test_mass_kg() - f.spec.chassis().mass_kg());
  f.params = make_vehicle_params(f.spec, testing::vehicle_dir(), f.scenario);
  VehicleState s = make_vehicle_state(f.params, f.scenario);
  s.speed_mps = 120 / units::kKmhPerMps;
  int checked = 0;
  while (s.speed_mps > 10 / units::kKmhPerMps) {
    const double v0 = s.speed_mps;
    const StepRecord r = advance(f.params, s, testing::step_clock(kStep_ns), coasting(f.params, s), Command{});
    const double expected =
        -(cd.f0_n() + cd.f1_n_per_mps() * v0 + cd.f2_n_per_mps2() * v0 * v0) / f.params.equivalent_mass_kg;
    ASSERT_NEAR(r.acceleration_mps2, expected, 1e-3 * std::fabs(expected))
        << "at " << v0 * units::kKmhPerMps << " km/h";
    ++checked;
  }
  EXPECT_GT(checked, 100);
}

// Published EPA target road load of this car (roadload_outlander_phev_epa2022.csv):
// 50 km/h -> 317.1 N, 100 km/h -> 657.8 N, 130 km/h -> 954.2 N.
TEST(Vehicle, RoadLoadAtTestMassMatchesThePublishedTable) {
  Fixture f = load();
  const double mass = f.spec.road_load().coast_down().test_mass_kg();
  EXPECT_NEAR(road_load_force_N(f.params.road, mass, 50 / units::kKmhPerMps, 0, 0, true), 317.1, 0.2);
  EXPECT_NEAR(road_load_force_N(f.params.road, mass, 100 / units::kKmhPerMps, 0, 0, true), 657.8, 0.2);
  EXPECT_NEAR(road_load_force_N(f.params.road, mass, 130 / units::kKmhPerMps, 0, 0, true), 954.2, 0.2);
  // Downhill the grade force is negative and equals m g sin(atan(grade)).
  const double flat = road_load_force_N(f.params.road, mass, 20, 0, 0, true);
  const double down = road_load_force_N(f.params.road, mass, 20, 0, -0.05, true);
  EXPECT_NEAR(flat - down, mass * kGravity_mps2 * std::sin(std::atan(0.05)), 0.01 * flat);
  // A head wind raises drag as (v + w)^2.
  const double windy = road_load_force_N(f.params.road, mass, 20, 5, 0, true);
  EXPECT_NEAR(windy - flat, 0.49685 * (25.0 * 25.0 - 20.0 * 20.0), 1e-6);
}

// Following a constant-speed trace in EV mode, the delivered wheel force equals the road
// load: tractive power = road-load power.
TEST(Vehicle, AtConstantSpeedTractivePowerEqualsRoadLoad) {
  for (double kmh : {30.0, 80.0, 120.0}) {
    Fixture f = load();
    VehicleState s = make_vehicle_state(f.params, f.scenario);
    const SampledCycle cycle = sample_cycle(constant_speed_cycle(kmh, 300, 1.0), kStep_ns);
    StepRecord r;
    for (uint64_t k = 0; k < cycle.steps; ++k) {
      const Measurement m = measure(f.params, s, cycle, k);
      r = advance(f.params, s, cycle, m, Command{Mode::kEv, 0, 0});
    }
    const double v = kmh / units::kKmhPerMps;
    EXPECT_NEAR(r.speed_mps, v, 0.01) << kmh;
    const double road_W = road_load_force_N(f.params.road, f.params.mass_kg, v, 0, 0, true) * v;
    EXPECT_NEAR(r.wheel_force_N * r.speed_mps, road_W, 0.005 * road_W) << kmh;
  }
}

// Per step: fuel + battery chemical energy = every loss + road work + kinetic change.
TEST(Vehicle, EachStepsEnergyBookkeepingCloses) {
  Fixture f = load(0, 30);
  VehicleState s = make_vehicle_state(f.params, f.scenario);
  const SampledCycle cycle = sample_cycle(library_cycle("wltc_class3b"), kStep_ns);
  const Mode modes[] = {Mode::kEv, Mode::kSeries, Mode::kParallel, Mode::kEngine};
  for (uint64_t k = 0; k < cycle.steps; ++k) {
    const Measurement m = measure(f.params, s, cycle, k);
    Command c{modes[(k / 200) % 4], 250.0, 60.0};
    if (c.mode == Mode::kParallel) c.engine_torque_Nm = 80.0;
    const StepRecord r = advance(f.params, s, cycle, m, c);
    const double sources = r.fuel_energy_J + r.battery_chemical_J;
    const double sinks = r.engine_loss_J + r.generator_loss_J + r.motor_loss_J + r.gear_loss_J + r.battery_loss_J +
                         r.auxiliary_J + r.brake_loss_J + r.road_load_J + r.kinetic_change_J - r.unserved_battery_J;
    ASSERT_NEAR(sources, sinks, 1e-6 * (std::fabs(sources) + 1.0)) << "step " << k;
    ASSERT_GE(r.motor_loss_J, -1e-9);
    ASSERT_GE(r.generator_loss_J, -1e-9);
    ASSERT_GE(r.gear_loss_J, -1e-6);
    ASSERT_GE(r.brake_loss_J, 0);
    ASSERT_GE(r.engine_loss_J, -1e-9);
  }
}

// Parallel at standstill cannot clutch the engine: the plant delivers series instead.
TEST(Vehicle, ParallelBelowTheClutchSpeedIsDeliveredAsSeries) {
  Fixture f = load();
  VehicleState s = make_vehicle_state(f.params, f.scenario);
  const SampledCycle cycle = sample_cycle(constant_speed_cycle(50, 60, 1.0), kStep_ns);
  const Measurement m = measure(f.params, s, cycle, 0);
  const StepRecord r = advance(f.params, s, cycle, m, Command{Mode::kParallel, 0, 50});
  EXPECT_EQ(r.mode, Mode::kSeries);
  EXPECT_TRUE(r.engine_on);
  EXPECT_TRUE(r.engine_started);
}

}  // namespace
}  // namespace phevsim
