// Engine model: properties of the scaled 4B12 map against the paper's Table 1 and the
// source (ADVISOR FC_PRIUS_JPN) figures, and the load-time validation.
#include "plant/engine.h"

#include <google/protobuf/text_format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "plant/common/error.h"
#include "plant/common/units.h"
#include "plant/electric_machine.h"
#include "support/vehicle_files.h"
#include "vehicle.pb.h"

namespace phevsim {
namespace {

// Paper Table 1 (and facts file S3): 99 kW @ 4500 rpm, 211 N·m @ 4500 rpm.
constexpr double kPaperMaxPower_W = 99e3;
constexpr double kPaperMaxTorque_Nm = 211.0;
constexpr double kPaperRatedSpeed_rpm = 4500.0;
// Source map (shared/data/engine_wot_atkinson_1p5L_prius_nhw10.csv): top WOT torque and
// its speed; the scaling of PROVENANCE maps the source onto Table 1 with these.
constexpr double kSourceMaxTorque_Nm = 101.97;
constexpr double kSourceRatedSpeed_rpm = 4000.0;

const std::string kVehicleDir = testing::vehicle_dir();
config::VehicleSpec load_vehicle(const std::string& file) { return testing::load_vehicle_spec(file); }

const EngineParams& engine() {
  static const EngineParams p = make_engine_params(load_vehicle("outlander_phev_2019.pbtxt").engine(), kVehicleDir);
  return p;
}

double bsfc_g_per_kWh(const EngineFlows& f, double speed_radps) {
  return units::kSecondsPerHour * f.fuel_gps / (f.torque_Nm * speed_radps / units::kWattsPerKw);
}

TEST(Engine, MaxPowerAndTorqueMatchPaperTable1) {
  const EngineParams& p = engine();
  EXPECT_NEAR(p.max_power_W, kPaperMaxPower_W, 0.02 * kPaperMaxPower_W);
  const double rated_radps = kPaperRatedSpeed_rpm * units::kRadpsPerRpm;
  EXPECT_NEAR(engine_max_torque_Nm(p, rated_radps), kPaperMaxTorque_Nm, 0.005 * kPaperMaxTorque_Nm);
  EXPECT_NEAR(rated_radps * engine_max_torque_Nm(p, rated_radps), kPaperMaxPower_W, 0.02 * kPaperMaxPower_W);
  // Nowhere on the curve more torque or power than Table 1 states.
  for (double rpm = 1000; rpm <= kPaperRatedSpeed_rpm; rpm += 10) {
    const double w = rpm * units::kRadpsPerRpm;
    EXPECT_LE(engine_max_torque_Nm(p, w), kPaperMaxTorque_Nm * 1.005) << rpm;
    EXPECT_LE(w * engine_max_torque_Nm(p, w), p.max_power_W * (1 + 1e-9)) << rpm;
  }
}

TEST(Engine, MinimumBsfcWithinWotIsTheSourcesAtkinsonFigure) {
  // Source: min BSFC inside WOT 219 g/kWh (PROVENANCE §3); an Atkinson engine lies 215-245.
  const EngineParams& p = engine();
  double min_bsfc = INFINITY;
  for (double rpm = 1000; rpm <= kPaperRatedSpeed_rpm; rpm += 25) {
    const double w = rpm * units::kRadpsPerRpm;
    const double wot = engine_max_torque_Nm(p, w);
    for (double frac = 0.1; frac <= 1.0 + 1e-12; frac += 0.01) {
      const EngineFlows f = engine_flows(p, w, frac * wot);
      min_bsfc = std::min(min_bsfc, bsfc_g_per_kWh(f, w));
    }
  }
  EXPECT_GE(min_bsfc, 215.0);
  EXPECT_LE(min_bsfc, 245.0);
}

TEST(Engine, ScalingPreservesSourceBsfcAtMapPoints) {
  // Rows of shared/data/engine_map_atkinson_1p5L_prius_nhw10.csv (ADVISOR FC_PRIUS_JPN):
  // speed rpm, torque N·m, bsfc g/kWh; all within WOT.
  struct SourcePoint {
    double speed_rpm, torque_Nm, bsfc_g_per_kWh;
  };
  const SourcePoint points[] = {
      {1500, 42.44, 268.3}, {2500, 59.53, 241.8}, {3000, 76.48, 232.2}, {2000, 25.49, 313.0}, {3500, 85.02, 232.4}};
  const double torque_scale = kPaperMaxTorque_Nm / kSourceMaxTorque_Nm;
  const double speed_scale = kPaperRatedSpeed_rpm / kSourceRatedSpeed_rpm;
  for (const auto& s : points) {
    const double w = s.speed_rpm * speed_scale * units::kRadpsPerRpm;
    const EngineFlows f = engine_flows(engine(), w, s.torque_Nm * torque_scale);
    EXPECT_FALSE(f.wot_limited);
    EXPECT_NEAR(bsfc_g_per_kWh(f, w), s.bsfc_g_per_kWh, 0.01 * s.bsfc_g_per_kWh) << s.speed_rpm << " rpm";
  }
}

TEST(Engine, WotLimitIsRespectedAndFlagged) {
  const EngineParams& p = engine();
  for (double rpm : {1000.0, 1700.0, 2600.0, 3900.0, 4500.0}) {
    const double w = rpm * units::kRadpsPerRpm;
    const double wot = engine_max_torque_Nm(p, w);
    const EngineFlows over = engine_flows(p, w, wot + 50.0);
    EXPECT_TRUE(over.wot_limited) << rpm;
    EXPECT_DOUBLE_EQ(over.torque_Nm, wot) << rpm;
    const EngineFlows at = engine_flows(p, w, wot);
    EXPECT_DOUBLE_EQ(over.fuel_gps, at.fuel_gps) << rpm;
    const EngineFlows part = engine_flows(p, w, 0.5 * wot);
    EXPECT_FALSE(part.wot_limited) << rpm;
    EXPECT_DOUBLE_EQ(part.torque_Nm, 0.5 * wot) << rpm;
    EXPECT_LT(part.fuel_gps, at.fuel_gps) << rpm;
  }
}

TEST(Engine, Co2PerFuelIsGasolineCarbonBalance) {
  // 0.866 carbon mass fraction x 44.01/12.01 = 3.17 g CO2 per g fuel.
  const EngineParams& p = engine();
  for (double rpm : {1000.0, 2000.0, 3300.0, 4500.0}) {
    for (double torque : {0.0, 60.0, 150.0}) {
      const EngineFlows f = engine_flows(p, rpm * units::kRadpsPerRpm, torque);
      ASSERT_GT(f.fuel_gps, 0.0);
      EXPECT_NEAR(f.co2_gps / f.fuel_gps, 3.17, 0.02);
    }
  }
}

TEST(Engine, FlowsArePhysicalAcrossTheOperatingRange) {
  const EngineParams& p = engine();
  for (double rpm = 1000; rpm <= 4500; rpm += 50) {
    const double w = rpm * units::kRadpsPerRpm;
    double previous_fuel = -1;
    for (double torque = 0; torque <= engine_max_torque_Nm(p, w); torque += 5) {
      const EngineFlows f = engine_flows(p, w, torque);
      EXPECT_GE(f.fuel_gps, p.motoring_fuel_gps_per_radps * w);
      EXPECT_GT(f.fuel_gps, previous_fuel) << "fuel rises with torque at " << rpm << " rpm";
      EXPECT_GE(f.hc_gps, 0.0);
      EXPECT_GE(f.co_gps, 0.0);
      EXPECT_GE(f.nox_gps, 0.0);
      // Efficiency below a Carnot-free sanity bound: brake power < 45 % of fuel power.
      EXPECT_LT(torque * w, 0.45 * f.fuel_gps * p.fuel_lhv_J_per_g);
      previous_fuel = f.fuel_gps;
    }
  }
  // Speed is clamped to idle..max, negative torque to 0.
  const EngineFlows below = engine_flows(p, 0.5 * p.idle_speed_radps, 50.0);
  const EngineFlows idle = engine_flows(p, p.idle_speed_radps, 50.0);
  EXPECT_DOUBLE_EQ(below.fuel_gps, idle.fuel_gps);
  const EngineFlows negative = engine_flows(p, 200.0, -30.0);
  EXPECT_DOUBLE_EQ(negative.torque_Nm, 0.0);
  EXPECT_FALSE(negative.wot_limited);
}

TEST(Engine, BestEfficiencyLineBurnsLeastFuelForItsPower) {
  const EngineParams& p = engine();
  for (double power_W : {5e3, 15e3, 30e3, 50e3, 75e3, 95e3}) {
    const double best_w = p.best_speed_radps_of_power_W(power_W);
    ASSERT_GE(best_w, p.idle_speed_radps * (1 - 1e-9));
    ASSERT_LE(best_w, p.max_speed_radps * (1 + 1e-9));
    const double best_torque = power_W / best_w;
    ASSERT_LE(best_torque, engine_max_torque_Nm(p, best_w) * (1 + 1e-6)) << power_W;
    const double best_fuel = engine_flows(p, best_w, best_torque).fuel_gps;
    for (double rpm = 1000; rpm <= 4500; rpm += 1) {
      const double w = rpm * units::kRadpsPerRpm;
      const double torque = power_W / w;
      if (torque > engine_max_torque_Nm(p, w)) continue;
      // 0.5 %: the line is tabulated every 0.5 kW and interpolated between.
      EXPECT_LE(best_fuel, engine_flows(p, w, torque).fuel_gps * 1.005) << power_W << " W at " << rpm << " rpm";
    }
  }
}

std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "/" + name;
  std::ofstream(path) << text;
  return path;
}

TEST(Engine, IncompleteGridIsRejectedWithFileAndPoint) {
  const std::string map = write_temp("engine_incomplete.csv",
                                     "speed_rpm,torque_Nm,fuel_gps,hc_gps,co_gps,nox_gps\n"
                                     "1000,0,0.2,0,0,0\n1000,100,1,0,0,0\n2000,0,0.4,0,0,0\n");
  const std::string wot = write_temp("engine_wot.csv", "speed_rpm,max_torque_Nm\n1000,100\n2000,100\n");
  config::EngineSpec spec;
  spec.set_map_file(map);
  spec.set_wot_file(wot);
  spec.set_max_speed_rpm(2000);
  try {
    make_engine_params(spec, "");
    FAIL() << "incomplete grid accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInput);
    EXPECT_NE(std::string(e.what()).find("engine_incomplete.csv"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("incomplete"), std::string::npos) << e.what();
  }
}

TEST(Engine, NegativeFlowIsRejectedWithLine) {
  const std::string map = write_temp("engine_negative.csv",
                                     "speed_rpm,torque_Nm,fuel_gps,hc_gps,co_gps,nox_gps\n"
                                     "1000,0,0.2,0,0,0\n1000,100,1,0,0,0\n2000,0,0.4,0,0,0\n2000,100,-2,0,0,0\n");
  const std::string wot = write_temp("engine_wot2.csv", "speed_rpm,max_torque_Nm\n1000,100\n2000,100\n");
  config::EngineSpec spec;
  spec.set_map_file(map);
  spec.set_wot_file(wot);
  spec.set_max_speed_rpm(2000);
  try {
    make_engine_params(spec, "");
    FAIL() << "negative fuel accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("engine_negative.csv:5:"), std::string::npos) << e.what();
  }
}

TEST(VehicleFiles, BothParseAndBuildEngineAndMachines) {
  for (const char* file : {"outlander_phev_2019.pbtxt", "outlander_phev_20kwh.pbtxt"}) {
    SCOPED_TRACE(file);
    const config::VehicleSpec spec = load_vehicle(file);
    ASSERT_TRUE(spec.IsInitialized());
    EXPECT_FALSE(spec.name().empty());
    EXPECT_TRUE(spec.road_load().has_coast_down());
    const EngineParams e = make_engine_params(spec.engine(), kVehicleDir);
    EXPECT_GT(e.max_power_W, 0.0);
    for (const auto* m : {&spec.front_motor(), &spec.rear_motor(), &spec.generator()}) {
      const MachineParams mp = make_machine_params(*m, kVehicleDir);
      EXPECT_GT(mp.max_speed_radps, 0.0);
      EXPECT_GT(machine_max_torque_Nm(mp, 0.0), 0.0);
    }
  }
}

}  // namespace
}  // namespace phevsim
