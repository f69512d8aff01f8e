// `phevsim cycle synth` as a command (orchestrator/cli/cycle_command.h): the written
// cycle equals the shipped one of the same targets and seed, and bad flags are errors
// with status 2. The synthesis itself is tested in tests/plant/cycles/cycle_synth_test.cpp.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "orchestrator/cli/cycle_command.h"
#include "plant/common/error.h"
#include "plant/cycles/drive_cycle.h"
#include "support/temp_dir.h"

namespace phevsim {
namespace {

using ::testing::HasSubstr;
using testing::left_partial_file;

// --- the command --------------------------------------------------------------------

std::string run_capturing(const std::vector<std::string>& args) {
  std::ostringstream buffer;
  std::streambuf* const saved = std::cout.rdbuf(buffer.rdbuf());
  try {
    run_cycle_command(args);
  } catch (...) {
    std::cout.rdbuf(saved);
    throw;
  }
  std::cout.rdbuf(saved);
  return buffer.str();
}

TEST(CycleSynthCommand, WritesTheCycleAndPrintsTargetsBesideAchieved) {
  const std::string out = ::testing::TempDir() + "/synth_cmd.csv";
  const std::string text = run_capturing(
      {"synth", "--total-time-s", "969", "--stop-time-s", "38", "--stops", "1", "--avg-driving-speed-kmh", "43.97",
       "--max-speed-kmh", "98.30", "--distance-km", "11.37134", "--hilliness-pct", "2.5", "--seed", "5", "--out", out});
  EXPECT_THAT(text, HasSubstr("statistic"));
  EXPECT_THAT(text, HasSubstr("target"));
  EXPECT_THAT(text, HasSubstr("achieved"));
  EXPECT_THAT(text, HasSubstr("max speed km/h"));
  EXPECT_THAT(text, HasSubstr("exact"));
  EXPECT_FALSE(left_partial_file(out));
  const DriveCycle written = load_cycle_csv(out);
  const DriveCycle shipped = library_cycle("tehran_5");  // same targets and seed
  EXPECT_EQ(written.speed_mps, shipped.speed_mps);
  EXPECT_EQ(written.grade_frac, shipped.grade_frac);
  std::filesystem::remove(out);
}

std::string command_error_of(const std::vector<std::string>& args) {
  try {
    run_capturing(args);
  } catch (const Error& e) {
    EXPECT_EQ(e.exit_status(), 2);
    return e.what();
  }
  return "";
}

TEST(CycleSynthCommand, BadFlagsAreErrorsWithStatus2) {
  const std::vector<std::string> good = {"synth",
                                         "--total-time-s",
                                         "600",
                                         "--stop-time-s",
                                         "60",
                                         "--stops",
                                         "5",
                                         "--avg-speed-kmh",
                                         "25",
                                         "--max-speed-kmh",
                                         "60",
                                         "--distance-km",
                                         "4.1667",
                                         "--out",
                                         ::testing::TempDir() + "/never.csv"};
  auto with = [&](const std::string& flag, const std::string& value) {
    auto args = good;
    for (size_t i = 0; i + 1 < args.size(); ++i)
      if (args[i] == flag) args[i + 1] = value;
    return args;
  };
  EXPECT_THAT(command_error_of(with("--stops", "two")), HasSubstr("--stops 'two'"));
  EXPECT_THAT(command_error_of(with("--distance-km", "4km")), HasSubstr("not a number"));
  EXPECT_THAT(command_error_of(with("--out", "x.txt")), HasSubstr("ending in .csv"));
  EXPECT_THAT(command_error_of(with("--avg-speed-kmh", "50")), HasSubstr("contradicts"));
  auto unknown = good;
  unknown.push_back("--speed");
  unknown.push_back("3");
  EXPECT_THAT(command_error_of(unknown), HasSubstr("unknown option '--speed'"));
  auto missing = good;
  missing.erase(missing.begin() + 1, missing.begin() + 3);
  EXPECT_THAT(command_error_of(missing), HasSubstr("missing --total-time-s"));
  EXPECT_FALSE(std::filesystem::exists(::testing::TempDir() + "/never.csv"));
  EXPECT_THAT(cycle_command_usage(), HasSubstr("--hilliness-pct"));
}

}  // namespace
}  // namespace phevsim
