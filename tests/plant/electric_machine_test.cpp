// Electric machines: energy-balance and limit properties of the three re-dimensioned
// ADVISOR machines against the ratings of the paper's Table 1 / the facts file.
#include "plant/electric_machine.h"

#include <google/protobuf/text_format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

#include "plant/common/error.h"
#include "plant/common/units.h"
#include "support/vehicle_files.h"
#include "vehicle.pb.h"

namespace phevsim {
namespace {

// Outlander PHEV 2019 top speed, facts file S3.
constexpr double kTopSpeed_kmh = 170.0;

const std::string kVehicleDir = testing::vehicle_dir();
config::VehicleSpec load_vehicle(const std::string& file) { return testing::load_vehicle_spec(file); }

struct Machine {
  const char* name;
  double rated_power_W;  // paper Table 1 / facts file (generator: estimate S8)
  double rated_torque_Nm;
  MachineParams params;
};

std::vector<Machine> machines() {
  const config::VehicleSpec v = load_vehicle("outlander_phev_2019.pbtxt");
  return {
      {"front motor", 60e3, 137.0, make_machine_params(v.front_motor(), kVehicleDir)},
      {"rear motor", 70e3, 195.0, make_machine_params(v.rear_motor(), kVehicleDir)},
      // Generator: 70 kW estimate (facts S8); its 100 N·m is a project choice (docs/vehicle-data.md).
      {"generator", 70e3, 100.0, make_machine_params(v.generator(), kVehicleDir)},
  };
}

bool within_limits(const MachineParams& p, double w, double t) {
  return t <= machine_max_torque_Nm(p, w) * (1 + 1e-12) && t >= machine_min_torque_Nm(p, w) * (1 + 1e-12);
}

TEST(ElectricMachine, LossesArePositiveInBothQuadrantsAtEveryGridPoint) {
  for (const Machine& m : machines()) {
    SCOPED_TRACE(m.name);
    const MachineParams& p = m.params;
    int motoring = 0, generating = 0;
    for (double w : p.loss_W.x()) {
      if (w > p.max_speed_radps) continue;
      for (double t : p.loss_W.y()) {
        if (!within_limits(p, w, t)) continue;
        const double mech_W = t * w;
        const double elec_W = machine_electrical_power_W(p, w, t);
        ASSERT_TRUE(std::isfinite(elec_W));
        if (mech_W > 0) {
          EXPECT_GT(elec_W, mech_W) << w << " rad/s, " << t << " N·m";
          ++motoring;
        } else if (mech_W < 0) {
          EXPECT_LT(std::fabs(elec_W), std::fabs(mech_W)) << w << " rad/s, " << t << " N·m";
          ++generating;
        }
      }
    }
    EXPECT_GT(motoring, 20);
    EXPECT_GT(generating, 20);
  }
}

TEST(ElectricMachine, StandstillTorqueCostsPositiveFinitePower) {
  for (const Machine& m : machines()) {
    SCOPED_TRACE(m.name);
    for (double frac : {-0.5, -0.1, 0.1, 0.5, 1.0}) {
      const double t = frac * m.rated_torque_Nm;
      const double elec_W = machine_electrical_power_W(m.params, 0.0, t);
      EXPECT_GT(elec_W, 0.0) << t;
      // A copper loss: well below the rated power at rated torque.
      EXPECT_LT(elec_W, 0.5 * m.rated_power_W) << t;
    }
  }
}

TEST(ElectricMachine, PeakEfficiencyIsThatOfAPermanentMagnetMachine) {
  for (const Machine& m : machines()) {
    SCOPED_TRACE(m.name);
    const MachineParams& p = m.params;
    double peak = 0;
    for (double w : p.loss_W.x()) {
      if (w <= 0 || w > p.max_speed_radps) continue;
      for (double t : p.loss_W.y()) {
        if (t == 0 || !within_limits(p, w, t)) continue;
        const double mech_W = t * w, elec_W = machine_electrical_power_W(p, w, t);
        peak = std::max(peak, mech_W > 0 ? mech_W / elec_W : elec_W / mech_W);
      }
    }
    EXPECT_GE(peak, 0.88);
    EXPECT_LE(peak, 0.97);
  }
}

TEST(ElectricMachine, LimitsAreRatedTorqueThenRatedPower) {
  for (const Machine& m : machines()) {
    SCOPED_TRACE(m.name);
    const MachineParams& p = m.params;
    for (double rpm : {0.0, 100.0, 1000.0}) {
      EXPECT_NEAR(machine_max_torque_Nm(p, rpm * units::kRadpsPerRpm), m.rated_torque_Nm, 1e-3 * m.rated_torque_Nm);
    }
    double best_power_W = 0;
    for (double w = 0; w <= p.max_speed_radps; w += 0.5) {
      const double t_max = machine_max_torque_Nm(p, w), t_min = machine_min_torque_Nm(p, w);
      EXPECT_GE(t_max, 0.0);
      EXPECT_LE(t_min, 0.0);
      EXPECT_LE(t_max * w, 1.01 * m.rated_power_W) << w;
      EXPECT_LE(-t_min * w, 1.01 * m.rated_power_W) << w;
      best_power_W = std::max(best_power_W, t_max * w);
    }
    EXPECT_NEAR(best_power_W, m.rated_power_W, 0.01 * m.rated_power_W);
  }
}

TEST(ElectricMachine, TorqueForPowerInvertsElectricalPower) {
  for (const Machine& m : machines()) {
    SCOPED_TRACE(m.name);
    const MachineParams& p = m.params;
    for (double frac_speed : {0.02, 0.1, 0.3, 0.55, 0.8, 1.0}) {
      const double w = frac_speed * p.max_speed_radps;
      for (double frac : {-1.0, -0.7, -0.3, -0.05, 0.05, 0.3, 0.7, 1.0}) {
        const double limit = frac > 0 ? machine_max_torque_Nm(p, w) : machine_min_torque_Nm(p, w);
        const double t = std::fabs(frac) * limit;
        const double target_W = machine_electrical_power_W(p, w, t);
        const double t_found = machine_torque_for_power_Nm(p, w, target_W);
        EXPECT_TRUE(within_limits(p, w, t_found));
        EXPECT_NEAR(machine_electrical_power_W(p, w, t_found), target_W, 1e-6 * std::fabs(target_W))
            << w << " rad/s, " << t << " N·m";
      }
    }
  }
}

TEST(ElectricMachine, PowerBeyondReachGivesTheTorqueLimit) {
  for (const Machine& m : machines()) {
    SCOPED_TRACE(m.name);
    const MachineParams& p = m.params;
    const double w = 0.5 * p.max_speed_radps;
    EXPECT_DOUBLE_EQ(machine_torque_for_power_Nm(p, w, 10 * m.rated_power_W), machine_max_torque_Nm(p, w));
    EXPECT_DOUBLE_EQ(machine_torque_for_power_Nm(p, w, -10 * m.rated_power_W), machine_min_torque_Nm(p, w));
  }
}

TEST(ElectricMachine, MaxSpeedsCoverTopSpeedThroughTheDriveline) {
  const config::VehicleSpec v = load_vehicle("outlander_phev_2019.pbtxt");
  const double wheel_radps = kTopSpeed_kmh / units::kKmhPerMps / v.chassis().wheel_radius_m();
  EXPECT_GE(v.front_motor().max_speed_rpm() * units::kRadpsPerRpm, wheel_radps * v.driveline().front_motor_ratio());
  EXPECT_GE(v.rear_motor().max_speed_rpm() * units::kRadpsPerRpm * (1 + 1e-4),
            wheel_radps * v.driveline().rear_motor_ratio());
  // The generator turns with the engine; it must reach the engine's max speed.
  EXPECT_GE(v.generator().max_speed_rpm(), v.engine().max_speed_rpm() * v.driveline().engine_to_generator_ratio());
}

std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "/" + name;
  std::ofstream(path) << text;
  return path;
}

TEST(ElectricMachine, OneQuadrantMapIsMirroredWithTheSameEfficiency) {
  constexpr double kEfficiency = 0.9;
  const std::string map = write_temp("machine_one_quadrant.csv",
                                     "speed_rpm,torque_Nm,efficiency\n"
                                     "0,0,0.9\n0,10,0.9\n0,20,0.9\n"
                                     "1000,0,0.9\n1000,10,0.9\n1000,20,0.9\n"
                                     "2000,0,0.9\n2000,10,0.9\n2000,20,0.9\n");
  const std::string lim =
      write_temp("machine_one_quadrant_limits.csv", "speed_rpm,max_torque_Nm,min_torque_Nm\n0,20,-20\n2000,20,-20\n");
  config::ElectricMachineSpec spec;
  spec.set_map_file(map);
  spec.set_limits_file(lim);
  spec.set_max_speed_rpm(2000);
  const MachineParams p = make_machine_params(spec, "");
  const double w = 1000 * units::kRadpsPerRpm;
  EXPECT_NEAR(machine_electrical_power_W(p, w, 10.0), 10.0 * w / kEfficiency, 1e-9 * 10.0 * w);
  EXPECT_NEAR(machine_electrical_power_W(p, w, -10.0), -10.0 * w * kEfficiency, 1e-9 * 10.0 * w);
}

TEST(ElectricMachine, LimitsOutsideTheMapAreRejected) {
  const std::string map = write_temp("machine_small.csv",
                                     "speed_rpm,torque_Nm,efficiency\n"
                                     "0,-10,0.9\n0,0,0.9\n0,10,0.9\n2000,-10,0.9\n2000,0,0.9\n2000,10,0.9\n");
  const std::string lim =
      write_temp("machine_small_limits.csv", "speed_rpm,max_torque_Nm,min_torque_Nm\n0,50,-10\n2000,50,-10\n");
  config::ElectricMachineSpec spec;
  spec.set_map_file(map);
  spec.set_limits_file(lim);
  spec.set_max_speed_rpm(2000);
  try {
    make_machine_params(spec, "");
    FAIL() << "limits beyond the map accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInput);
    EXPECT_NE(std::string(e.what()).find("machine_small_limits.csv:2:"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace phevsim
