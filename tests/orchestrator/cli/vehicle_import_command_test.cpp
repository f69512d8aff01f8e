// `phevsim vehicle show` and `phevsim cycle import`: what they print, and bad inputs
// rejected with the exit status of their kind, a message naming the file, line or
// field, and no output written.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "orchestrator/cli/cycle_command.h"
#include "orchestrator/cli/vehicle_command.h"
#include "plant/common/error.h"
#include "plant/cycles/drive_cycle.h"
#include "support/temp_dir.h"

namespace phevsim {
namespace {

using ::testing::HasSubstr;
using testing::left_partial_file;
using testing::read_text;
using testing::source_path;
using testing::TempDir;

// Runs a command with std::cout captured; restores std::cout even when it throws.
template <typename Command>
std::string run(Command command, const std::vector<std::string>& args) {
  std::ostringstream buffer;
  std::streambuf* const saved = std::cout.rdbuf(buffer.rdbuf());
  try {
    command(args);
  } catch (...) {
    std::cout.rdbuf(saved);
    throw;
  }
  std::cout.rdbuf(saved);
  return buffer.str();
}

struct Failure {
  int status = 0;
  std::string message;
  std::string printed;
};

template <typename Command>
Failure failure_of(Command command, const std::vector<std::string>& args) {
  std::ostringstream buffer;
  std::streambuf* const saved = std::cout.rdbuf(buffer.rdbuf());
  Failure f;
  try {
    command(args);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    f.status = e.exit_status();
    f.message = e.what();
  }
  std::cout.rdbuf(saved);
  f.printed = buffer.str();
  return f;
}

const char* const kVehicle2019 = "plant/data/vehicles/outlander_phev_2019.pbtxt";

TEST(VehicleShow, PrintsEveryValueWithItsSource) {
  TempDir dir;
  const std::string copy = dir.write("my_car.pbtxt", read_text(source_path(kVehicle2019)));
  const std::string out = run(run_vehicle_command, {"show", copy});
  EXPECT_THAT(out, HasSubstr("chassis.mass_kg = 2019  [file]"));
  EXPECT_THAT(out, HasSubstr("chassis.rotating_mass_fraction = 0.03  [default]"));
  EXPECT_THAT(out, HasSubstr("engine.map_file = \"" + source_path("plant/data/maps/engine_4b12_2p4L.csv") +
                             "\"  [file, \"../maps/engine_4b12_2p4L.csv\" found by name in the data library "
                             "plant/data/maps]"));
  EXPECT_THAT(out, HasSubstr("engine.peak_power_kW = (none)  [default]"));
  EXPECT_THAT(out, HasSubstr("battery.nominal_energy_kWh = "));
  // One line per field of the schema (the chosen road-load model only).
  EXPECT_THAT(out, HasSubstr("road_load.coast_down.f0_N = 168.12  [file]"));
  EXPECT_THAT(out, ::testing::Not(HasSubstr("road_load.physical.")));
}

TEST(VehicleShow, AScenarioShowsItsOverrideAndTheScaledValues) {
  TempDir dir;
  const std::string scenario =
      dir.write("s.pbtxt", "name: \"s\" vehicle_file: \"" + source_path(kVehicle2019) +
                               "\" cycle { library: \"udds\" } initial_soc_pct: 90 controller { name: \"cdcs\" }\n"
                               "vehicle_override { engine { peak_power_kW: 100 } battery { parallel_cells: 2 } }\n");
  const std::string out = run(run_vehicle_command, {"show", "--scenario", scenario});
  EXPECT_THAT(out, HasSubstr("battery.parallel_cells = 2  [override]"));
  EXPECT_THAT(out, HasSubstr("battery.series_cells = 80  [file]"));
  EXPECT_THAT(out, HasSubstr("engine.peak_power_kW = 100  [override]"));
  EXPECT_THAT(out, ::testing::ContainsRegex("engine.peak_power_kW = [0-9.]+  \\[scaled x[0-9.]+\\]"));
}

TEST(VehicleShow, BadInputsExitWithTwoNamingTheFileLineOrField) {
  TempDir dir;
  const std::string bad = dir.write("bad.pbtxt", std::string("name: \"x\"\nchassis {\n  mass_kg: -5\n}\n"));
  Failure f = failure_of(run_vehicle_command, {"show", bad});
  EXPECT_EQ(f.status, 2);
  EXPECT_THAT(f.message, HasSubstr(bad + ":3:"));
  EXPECT_THAT(f.message, HasSubstr("chassis.mass_kg"));
  EXPECT_EQ(f.printed, "");
  f = failure_of(run_vehicle_command, {"show", dir.file("missing.pbtxt")});
  EXPECT_EQ(f.status, 2);
  EXPECT_THAT(f.message, HasSubstr("missing.pbtxt"));
  f = failure_of(run_vehicle_command, {"show", "--colour"});
  EXPECT_EQ(f.status, 2);
  EXPECT_THAT(f.message, HasSubstr("--colour"));
  f = failure_of(run_vehicle_command, {"show"});
  EXPECT_EQ(f.status, 2);
  EXPECT_EQ(f.printed, "");
}

const char* const kTrack =
    "<?xml version=\"1.0\"?>\n<gpx version=\"1.1\"><trk><trkseg>\n"
    "<trkpt lat=\"48.0000\" lon=\"11.5\"><ele>500</ele><time>2024-05-01T08:00:00Z</time></trkpt>\n"
    "<trkpt lat=\"48.0001\" lon=\"11.5\"><ele>500.4</ele><time>2024-05-01T08:00:01Z</time></trkpt>\n"
    "<trkpt lat=\"48.0003\" lon=\"11.5\"><ele>500.9</ele><time>2024-05-01T08:00:02Z</time></trkpt>\n"
    "<trkpt lat=\"48.0005\" lon=\"11.5\"><ele>501.2</ele><time>2024-05-01T10:00:03+02:00</time></trkpt>\n"
    "<trkpt lat=\"48.0006\" lon=\"11.5\"><ele>501.1</ele><time>2024-05-01T08:00:04Z</time></trkpt>\n"
    "</trkseg></trk></gpx>\n";

TEST(CycleImportCommand, WritesALibraryCycleAndReportsWhatChanged) {
  TempDir dir;
  const std::string gpx = dir.write("drive.gpx", kTrack);
  const std::string out_csv = dir.file("drive.csv");
  const std::string out = run(run_cycle_command, {"import", gpx, "--out", out_csv, "--speed-window-s", "0"});
  EXPECT_THAT(out, HasSubstr("speed from"));
  EXPECT_THAT(out, HasSubstr("positions (haversine)"));
  EXPECT_THAT(out, HasSubstr("climb before / after m"));
  const DriveCycle c = load_cycle_csv(out_csv);
  ASSERT_EQ(c.time_s.size(), 5u);
  // 0.0006 degrees of latitude, about 66.7 m, in 4 s.
  EXPECT_NEAR(cycle_stats(c).distance_m, 66.7, 1.0);
}

TEST(CycleImportCommand, BadInputsAreRejectedAndNothingIsWritten) {
  TempDir dir;
  const std::string gpx = dir.write("drive.gpx", kTrack);
  const std::string out_csv = dir.file("out.csv");
  struct Case {
    std::vector<std::string> args;
    int status;
    std::string names;
  };
  const std::string broken = dir.write("broken.gpx", "<gpx>\n<trk>\n<trkseg>\n</trk>\n</gpx>\n");
  const std::string no_speed = dir.write("log.csv", "time_s,altitude_m\n0,1\n1,2\n");
  const std::vector<Case> cases = {
      {{"import", gpx, "--out", out_csv, "--step-s", "0"}, 2, "--step-s"},
      {{"import", gpx, "--out", out_csv, "--altitude-window-m", "much"}, 2, "--altitude-window-m"},
      {{"import", gpx, "--out", dir.file("out.txt")}, 2, "--out"},
      {{"import", gpx}, 2, "--out"},
      {{"import", "--out", out_csv}, 2, "FILE"},
      {{"import", gpx, "--out", out_csv, "--smooth"}, 2, "--smooth"},
      {{"import", broken, "--out", out_csv}, 3, broken + ":"},
      {{"import", no_speed, "--out", out_csv}, 3, no_speed},
      {{"import", dir.file("none.gpx"), "--out", out_csv}, 3, "none.gpx"},
  };
  for (const Case& c : cases) {
    const Failure f = failure_of(run_cycle_command, c.args);
    EXPECT_EQ(f.status, c.status) << f.message;
    EXPECT_THAT(f.message, HasSubstr(c.names));
    EXPECT_EQ(f.printed, "") << f.message;
    EXPECT_FALSE(std::filesystem::exists(out_csv)) << f.message;
    EXPECT_FALSE(left_partial_file(out_csv)) << f.message;
  }
}

}  // namespace
}  // namespace phevsim
