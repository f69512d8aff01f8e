// The shipped vehicle files, parsed for plant-level tests (no range validation:
// that is the config loader's, tested in tests/orchestrator).
#pragma once

#include <string>

#include <google/protobuf/text_format.h>
#include <gtest/gtest.h>

#include "support/temp_dir.h"
#include "vehicle.pb.h"

namespace phevsim::testing {

inline std::string vehicle_dir() { return source_path("plant/data/vehicles"); }

inline config::VehicleSpec load_vehicle_spec(const std::string& file) {
  config::VehicleSpec spec;
  EXPECT_TRUE(google::protobuf::TextFormat::ParseFromString(read_text(vehicle_dir() + "/" + file), &spec)) << file;
  return spec;
}

}  // namespace phevsim::testing
