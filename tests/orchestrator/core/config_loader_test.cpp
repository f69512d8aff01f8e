// Bad configuration is rejected at load with file, line, field and the allowed
// range; the command line exits with status 2 and leaves no output behind.
#include "orchestrator/core/config_loader.h"

#include <gmock/gmock.h>
#include <google/protobuf/text_format.h>
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <regex>

#include "plant/common/error.h"
#include "support/temp_dir.h"

namespace phevsim {
namespace {

using ::testing::HasSubstr;
using testing::left_partial_file;
using testing::read_text;
using testing::source_path;
using testing::TempDir;

// A copy of the 2019 vehicle and a WLTC scenario in a temp folder, with the map and
// cell folders linked so that relative paths resolve; `edit` changes one line.
class BadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    std::filesystem::create_directory_symlink(source_path("plant/data/maps"), dir_.file("maps"));
    std::filesystem::create_directory_symlink(source_path("plant/data/cells"), dir_.file("cells"));
    vehicle_text_ =
        std::regex_replace(read_text(source_path("plant/data/vehicles/outlander_phev_2019.pbtxt")),
                           std::regex("soc_forecaster_file: \"[^\"]+\""),
                           "soc_forecaster_file: \"" + source_path("controller/data/soc_predictor_2019.pt") + "\"");
    scenario_text_ =
        "name: \"t\"\n"
        "vehicle_file: \"vehicles/v.pbtxt\"\n"
        "cycle { library: \"wltc_class3b\" }\n"
        "initial_soc_pct: 90\n"
        "controller { name: \"cdcs\" }\n";
  }
  // Writes both files; returns the scenario path.
  std::string write(const std::string& scenario, const std::string& vehicle) {
    dir_.write("vehicles/v.pbtxt", vehicle);
    return dir_.write("s.pbtxt", scenario);
  }
  std::string replace(std::string text, const std::string& pattern, const std::string& by) {
    const std::regex re(pattern);
    EXPECT_TRUE(std::regex_search(text, re)) << pattern;
    return std::regex_replace(text, re, by, std::regex_constants::format_first_only);
  }
  // The message of the error loading throws: a configuration error (exit status 2),
  // or `code` (a bad or unknown cycle is bad input, 3).
  std::string load_error(const std::string& scenario_path, ErrorCode code = ErrorCode::kConfig) {
    try {
      load_scenario(scenario_path);
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), code) << e.what();
      EXPECT_EQ(e.exit_status(), static_cast<int>(code));
      return e.what();
    }
    ADD_FAILURE() << "no error for " << scenario_path;
    return "";
  }
  TempDir dir_;
  std::string vehicle_text_, scenario_text_;
};

TEST_F(BadInput, ValidFilesLoad) {
  const auto s = load_scenario(write(scenario_text_, vehicle_text_));
  EXPECT_EQ(s.spec.initial_soc_pct(), 90);
  EXPECT_GT(s.sampled.steps, 17000u);
}

TEST_F(BadInput, TypoInAFieldNameNamesLineAndField) {
  const std::string msg =
      load_error(write(replace(scenario_text_, "initial_soc_pct", "initial_soc_pc"), vehicle_text_));
  EXPECT_THAT(msg, HasSubstr("s.pbtxt:4:"));
  EXPECT_THAT(msg, HasSubstr("initial_soc_pc"));
}

TEST_F(BadInput, SyntaxErrorNamesTheLine) {
  const std::string msg =
      load_error(write(replace(scenario_text_, "initial_soc_pct: 90", "initial_soc_pct 90 }"), vehicle_text_));
  EXPECT_THAT(msg, HasSubstr("s.pbtxt:4:"));
}

TEST_F(BadInput, SocOutsideZeroToHundredIsRejectedWithTheRange) {
  const std::string msg =
      load_error(write(replace(scenario_text_, "initial_soc_pct: 90", "initial_soc_pct: 120"), vehicle_text_));
  EXPECT_THAT(msg, HasSubstr("s.pbtxt:4: field 'initial_soc_pct' = 120 is out of range; allowed [0, 100]"));
}

TEST_F(BadInput, NegativeMassIsRejectedWithFileLineFieldAndRange) {
  const std::string v = replace(vehicle_text_, "mass_kg: [0-9.]+", "mass_kg: -5");
  const std::string msg = load_error(write(scenario_text_, v));
  EXPECT_THAT(msg, HasSubstr("v.pbtxt:"));
  EXPECT_THAT(msg, HasSubstr("field 'chassis.mass_kg' = -5 is out of range; allowed (100, 40000]"));
  // The line named is the line of the field.
  const std::regex line_re("v\\.pbtxt:([0-9]+):");
  std::smatch match;
  ASSERT_TRUE(std::regex_search(msg, match, line_re));
  const int line = std::stoi(match[1]);
  std::istringstream lines(v);
  std::string text;
  for (int i = 0; i < line; ++i) std::getline(lines, text);
  EXPECT_THAT(text, HasSubstr("mass_kg: -5"));
}

TEST_F(BadInput, EfficiencyAboveOneIsRejected) {
  std::string v = vehicle_text_;
  if (v.find("gear_efficiency") == std::string::npos) {
    v = replace(v, "driveline \\{", "driveline {\n  gear_efficiency: 1.2");
  } else {
    v = replace(v, "gear_efficiency: [0-9.]+", "gear_efficiency: 1.2");
  }
  EXPECT_THAT(load_error(write(scenario_text_, v)),
              HasSubstr("field 'driveline.gear_efficiency' = 1.2 is out of range; allowed [0.5, 1]"));
}

TEST_F(BadInput, MissingRequiredFieldIsNamed) {
  const std::string msg = load_error(write(replace(scenario_text_, "initial_soc_pct: 90\n", ""), vehicle_text_));
  EXPECT_THAT(msg, HasSubstr("missing required field 'initial_soc_pct'"));
}

TEST_F(BadInput, MissingReferencedFileIsNamed) {
  const std::string msg =
      load_error(write(replace(scenario_text_, "vehicles/v.pbtxt", "vehicles/nope.pbtxt"), vehicle_text_));
  EXPECT_THAT(msg, HasSubstr("s.pbtxt:2: field 'vehicle_file': file 'vehicles/nope.pbtxt' not found"));
}

TEST_F(BadInput, MissingMapFileIsNamed) {
  const std::string v = replace(vehicle_text_, "map_file: \"[^\"]+\"", "map_file: \"../maps/missing.csv\"");
  EXPECT_THAT(load_error(write(scenario_text_, v)), HasSubstr("file '../maps/missing.csv' not found"));
}

TEST_F(BadInput, UnknownControllerListsTheValidOnes) {
  const std::string msg = load_error(write(replace(scenario_text_, "\"cdcs\"", "\"fuzzy\""), vehicle_text_));
  EXPECT_THAT(msg, HasSubstr("unknown controller 'fuzzy' (valid: cdcs, ev"));
}

TEST_F(BadInput, UnknownLibraryCycleListsTheValidOnes) {
  const std::string msg =
      load_error(write(replace(scenario_text_, "wltc_class3b", "wltc_typo"), vehicle_text_), ErrorCode::kInput);
  EXPECT_THAT(msg, HasSubstr("wltc_class3b"));
  EXPECT_THAT(msg, HasSubstr("wltc_typo"));
}

TEST_F(BadInput, BadCycleRowIsNamed) {
  dir_.write("c.csv", "time_s,speed_kmh\n0,0\n1,10\n1,12\n");
  const std::string msg = load_error(
      write(replace(scenario_text_, "library: \"wltc_class3b\"", "file: \"c.csv\""), vehicle_text_), ErrorCode::kInput);
  EXPECT_THAT(msg, HasSubstr("c.csv:4"));
}

TEST_F(BadInput, AMisspelledFieldGetsTheNearestFieldSuggested) {
  EXPECT_THAT(load_error(write(scenario_text_ + "payload_kgs: 80\n", vehicle_text_)),
              HasSubstr("no field named \"payload_kgs\". (did you mean 'payload_kg'?)"));
  EXPECT_THAT(load_error(write(replace(scenario_text_, "initial_soc_pct", "inital_soc_pct"), vehicle_text_)),
              HasSubstr("(did you mean 'initial_soc_pct'?)"));
  // Inside a nested message of the vehicle file: the fields of that message.
  EXPECT_THAT(load_error(write(scenario_text_, replace(vehicle_text_, "mass_kg:", "mass_kgg:"))),
              HasSubstr("(did you mean 'mass_kg'?)"));
  // A word far from every field is not a typo: no guess.
  const std::string far = load_error(write(scenario_text_ + "colour_of_the_car: 1\n", vehicle_text_));
  EXPECT_THAT(far, HasSubstr("colour_of_the_car"));
  EXPECT_THAT(far, ::testing::Not(HasSubstr("did you mean")));
}

TEST(NearestFieldName, IsTheFieldWithFewestEditsWithinATyposReach) {
  const auto& d = *config::ScenarioSpec::descriptor();
  EXPECT_EQ(nearest_field_name(d, "payload_kgs"), "payload_kg");
  EXPECT_EQ(nearest_field_name(d, "initial_soh_pc"), "initial_soh_pct");
  EXPECT_EQ(nearest_field_name(d, "step_n"), "step_ns");
  EXPECT_EQ(nearest_field_name(d, "xyz"), "");
}

TEST_F(BadInput, AParameterBlockOfAControllerNotSelectedIsRejected) {
  const std::string msg = load_error(write(
      replace(scenario_text_, "controller \\{ name: \"cdcs\" \\}", "controller {\n  name: \"fuzzy_ml\"\n  ecms { }\n}"),
      vehicle_text_));
  EXPECT_THAT(msg, HasSubstr("s.pbtxt:7:"));
  EXPECT_THAT(msg, HasSubstr("field 'controller.ecms'"));
  EXPECT_THAT(msg, HasSubstr("the selected controller is 'fuzzy_ml'"));
  // The block of the selected controller is its parameters.
  EXPECT_NO_THROW(load_scenario(write(replace(scenario_text_, "controller \\{ name: \"cdcs\" \\}",
                                              "controller { name: \"cdcs\" cdcs { sustain_soc_pct: 30 } }"),
                                      vehicle_text_)));
}

// A loaded scenario written out (a farm's scenario.pbtxt) loads again once the blocks
// the loader completed for every controller (charge-sustaining targets) are dropped.
TEST_F(BadInput, ALoadedScenarioWrittenOutLoadsAgain) {
  const LoadedScenario loaded = load_scenario(write(scenario_text_ + "charge_sustaining_test: true\n", vehicle_text_));
  config::ScenarioSpec spec = loaded.spec;
  ASSERT_TRUE(spec.controller().has_ecms()) << "the loader sets every controller's target";
  std::string text;
  google::protobuf::TextFormat::PrintToString(spec, &text);
  EXPECT_THAT(load_error(dir_.write("again.pbtxt", text)), HasSubstr("the selected controller is 'cdcs'"));
  drop_unselected_controller_blocks(spec.mutable_controller());
  EXPECT_TRUE(spec.controller().has_cdcs());
  EXPECT_FALSE(spec.controller().has_ecms());
  google::protobuf::TextFormat::PrintToString(spec, &text);
  EXPECT_EQ(load_scenario(dir_.write("again.pbtxt", text)).spec.controller().cdcs().sustain_soc_pct(),
            loaded.spec.controller().cdcs().sustain_soc_pct());
}

TEST_F(BadInput, OutputDirectoryIsRelativeToTheScenarioFile) {
  const std::string scenario = write(scenario_text_ + "output { directory: \"results/a\" }\n", vehicle_text_);
  EXPECT_EQ(load_scenario(scenario).spec.output().directory(),
            std::filesystem::absolute(dir_.file("results/a")).lexically_normal().string());
  // Absent: "out", left to the command line (relative to the working directory).
  EXPECT_EQ(load_scenario(write(scenario_text_, vehicle_text_)).spec.output().directory(), "out");
}

// The command line: status 2, message on stderr, and no output folder or file.
TEST_F(BadInput, CommandLineExitsWithTwoAndWritesNothing) {
  const std::string scenario =
      write(replace(scenario_text_, "initial_soc_pct: 90", "initial_soc_pct: -1"), vehicle_text_);
  const std::string out = dir_.file("out");
  const std::string cmd =
      std::string(PHEVSIM_BINARY) + " run " + scenario + " --out " + out + " 2>" + dir_.file("err.txt");
  const int status = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 2);
  EXPECT_THAT(read_text(dir_.file("err.txt")), HasSubstr("field 'initial_soc_pct' = -1 is out of range"));
  EXPECT_FALSE(std::filesystem::exists(out));
}

TEST_F(BadInput, CommandLineSucceedsAndWritesTraceAndSummary) {
  const std::string scenario = write(replace(scenario_text_, "wltc_class3b", "udds"), vehicle_text_);
  const std::string out = dir_.file("out");
  const std::string cmd = std::string(PHEVSIM_BINARY) + " run " + scenario + " --quiet --out " + out;
  const int status = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_TRUE(std::filesystem::exists(out + "/trace.csv"));
  EXPECT_TRUE(std::filesystem::exists(out + "/summary.json"));
  EXPECT_FALSE(left_partial_file(out + "/trace.csv"));
  // One row per 0.1 s step of the 1369 s UDDS plus the header.
  const std::string trace = read_text(out + "/trace.csv");
  EXPECT_EQ(std::count(trace.begin(), trace.end(), '\n'), 13690 + 1);
}

}  // namespace
}  // namespace phevsim
