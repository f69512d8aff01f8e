// The shipped vehicle files, parsed for plant-level tests (no range validation:
// that is the config loader's, tested in tests/orchestrator).
#pragma once

#include <google/protobuf/text_format.h>
#include <gtest/gtest.h>

#include <string>

#include "plant/vehicle.h"
#include "scenario.pb.h"
#include "support/temp_dir.h"
#include "vehicle.pb.h"

namespace phevsim::testing {

// advance() takes the step length from the cycle that gave the measurement; a test
// that makes its Measurement by hand steps on this cycle of no samples.
inline SampledCycle step_clock(uint64_t step_ns) {
  SampledCycle c;
  c.step_ns = step_ns;
  return c;
}

inline std::string vehicle_dir() { return source_path("plant/data/vehicles"); }

inline config::VehicleSpec load_vehicle_spec(const std::string& file) {
  config::VehicleSpec spec;
  EXPECT_TRUE(google::protobuf::TextFormat::ParseFromString(read_text(vehicle_dir() + "/" + file), &spec)) << file;
  return spec;
}

// The 2019 car at rest with a given SOC (everything else the scenario's defaults).
struct VehicleAtRest {
  config::ScenarioSpec scenario;
  VehicleParams params;
  VehicleState state;
};

inline VehicleAtRest vehicle_2019_at_rest(double soc_pct) {
  VehicleAtRest f;
  f.scenario.set_initial_soc_pct(soc_pct);
  f.params = make_vehicle_params(load_vehicle_spec("outlander_phev_2019.pbtxt"), vehicle_dir(), f.scenario);
  f.state = make_vehicle_state(f.params, f.scenario);
  return f;
}

}  // namespace phevsim::testing
