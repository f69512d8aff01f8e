// Command lines are parsed by CLI11 (orchestrator/core/command_line.h): an unknown
// option, a bad value or a missing argument is an Error(kConfig) naming the command,
// the option and what is allowed; --help prints the command's usage and stops.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "controller/energy_manager.h"
#include "orchestrator/cli/controllers_command.h"
#include "orchestrator/cli/farm_command.h"
#include "orchestrator/cli/run_command.h"
#include "orchestrator/studies/reproduce.h"
#include "plant/common/error.h"

namespace phevsim {
namespace {
using ::testing::HasSubstr;

// What `f` prints on stdout.
template <typename F>
std::string stdout_of(F f) {
  std::ostringstream buffer;
  std::streambuf* const saved = std::cout.rdbuf(buffer.rdbuf());
  try {
    f();
  } catch (...) {
    std::cout.rdbuf(saved);
    throw;
  }
  std::cout.rdbuf(saved);
  return buffer.str();
}

std::string run_error(const std::vector<std::string>& args) {
  RunRequest request;
  try {
    parse_run_args(args, &request);
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kConfig) << e.what();
    return e.what();
  }
  ADD_FAILURE() << "accepted";
  return "";
}

std::string farm_error(const std::vector<std::string>& args) {
  FarmRequest request;
  try {
    parse_farm_args(args, &request);
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kConfig) << e.what();
    return e.what();
  }
  ADD_FAILURE() << "accepted";
  return "";
}

TEST(CommandLine, RunParsesItsOptions) {
  RunRequest r;
  ASSERT_TRUE(parse_run_args({"s.pbtxt", "--out", "o", "--in-process", "--quiet", "--no-files", "--group", "g"}, &r));
  EXPECT_EQ(r.scenario_path, "s.pbtxt");
  EXPECT_EQ(r.out_dir, "o");
  EXPECT_TRUE(r.in_process);
  EXPECT_TRUE(r.quiet);
  EXPECT_FALSE(r.write_files);
  EXPECT_EQ(r.group, "g");
  RunRequest defaults;
  ASSERT_TRUE(parse_run_args({"s.pbtxt"}, &defaults));
  EXPECT_FALSE(defaults.in_process) << "the command line runs over DDS unless told";
  EXPECT_TRUE(defaults.write_files);
}

TEST(CommandLine, AnUnknownOptionIsNamedWithTheAllowedOnes) {
  const std::string e = run_error({"s.pbtxt", "--outt", "o"});
  EXPECT_THAT(e, HasSubstr("run: unknown option '--outt'"));
  EXPECT_THAT(e, HasSubstr("allowed: "));
  EXPECT_THAT(e, HasSubstr("--out"));
  EXPECT_THAT(e, HasSubstr("--in-process"));
  EXPECT_THAT(e, HasSubstr("phevsim run --help"));
}

TEST(CommandLine, MissingAndExtraArgumentsAreErrors) {
  EXPECT_THAT(run_error({}), HasSubstr("SCENARIO is required"));
  EXPECT_THAT(run_error({"s.pbtxt", "--out"}), HasSubstr("--out"));
  EXPECT_THAT(run_error({"a.pbtxt", "b.pbtxt"}), HasSubstr("unexpected argument 'b.pbtxt'"));
  EXPECT_THAT(run_error({"s.pbtxt", "--in-process", "--attach"}), HasSubstr("excludes"));
}

TEST(CommandLine, ABadValueSaysWhatIsAllowed) {
  EXPECT_THAT(farm_error({"f.pbtxt", "--workers", "many"}),
              HasSubstr("--workers: 'many' is not a whole number in 0 ... 64"));
  EXPECT_THAT(farm_error({"f.pbtxt", "--workers", "65"}), HasSubstr("0 ... 64"));
  EXPECT_THAT(farm_error({"f.pbtxt", "--lanes", "0"}), HasSubstr("--lanes"));
  EXPECT_THAT(farm_error({"f.pbtxt", "--resume", "--fresh"}), HasSubstr("--fresh"));
  FarmRequest f;
  ASSERT_TRUE(parse_farm_args({"f.pbtxt", "--workers", "0", "--lanes", "4", "--dry-run"}, &f));
  EXPECT_EQ(f.workers, 0);
  EXPECT_EQ(f.lanes, 4);
  EXPECT_TRUE(f.dry_run);
  ReproduceRequest r;
  EXPECT_THROW(parse_reproduce_args({"--workers", "0"}, &r), Error);
}

TEST(CommandLine, HelpPrintsTheUsageAndStops) {
  RunRequest r;
  bool parsed = true;
  const std::string text = stdout_of([&] { parsed = parse_run_args({"--bogus", "--help"}, &r); });
  EXPECT_FALSE(parsed);
  EXPECT_EQ(text, run_usage());
  EXPECT_THAT(text, HasSubstr("relative to the working directory"));
  EXPECT_THAT(text, HasSubstr("exit status:"));
}

TEST(ControllersCommand, ListsEveryControllerWithADescription) {
  const std::string text = stdout_of([] { EXPECT_EQ(controllers_command({}), 0); });
  std::istringstream lines(text);
  std::vector<std::string> names;
  for (std::string line; std::getline(lines, line);) {
    const size_t gap = line.find("  ");
    ASSERT_NE(gap, std::string::npos) << line;
    names.push_back(line.substr(0, gap));
    EXPECT_GT(line.size(), gap + 10) << "a description: " << line;
  }
  EXPECT_EQ(names, energy_manager_names());
  EXPECT_THROW(controllers_command({"--all"}), Error);
}

}  // namespace
}  // namespace phevsim
