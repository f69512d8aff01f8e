// `phevsim rank`: every controller against the DP optimum on WLTC, charge-sustaining
// from 30 %. The optimum is a bound: a controller below it means a bug (in it, in the
// DP, or in the comparison).
#include "orchestrator/studies/rank.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "controller/energy_manager.h"
#include "plant/common/error.h"
#include "support/temp_dir.h"

namespace phevsim {
namespace {

// DP is optimal for its quasi-static model; the plant differs from it by the DP's own
// estimate-vs-replay error, measured and bounded at 2 % on WLTC
// (DpVehicle.WltcReplayMatchesTheEstimateAndEndsChargeSustaining). At the same final SOC
// a controller may therefore sit at most that far below DP without a bug.
constexpr double kModelMismatch_pct = 2.0;

class RankWltc : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    RankRequest r;
    r.cycles = {"wltc_class3b"};
    r.initial_soc_pct = 30;
    rows_ = new std::vector<RankRow>(rank_controllers(r));
  }
  static void TearDownTestSuite() {
    delete rows_;
    rows_ = nullptr;
  }
  static const RankRow& dp() {
    for (const auto& r : *rows_) {
      if (r.controller == "dp") return r;
    }
    throw Error(ErrorCode::kRuntime, "no dp row");
  }
  static std::vector<RankRow>* rows_;
};
std::vector<RankRow>* RankWltc::rows_ = nullptr;

// Every controller the factory knows (but "ev") has a row, and every run succeeded.
TEST_F(RankWltc, EveryControllerIsRanked) {
  for (const auto& name : energy_manager_names()) {
    if (name == "ev") continue;
    bool found = false;
    for (const auto& r : *rows_) {
      if (r.controller != name) continue;
      found = true;
      EXPECT_EQ(r.status, "ok") << name;
    }
    EXPECT_TRUE(found) << name;
  }
  ASSERT_EQ(dp().status, "ok");
  EXPECT_FALSE(dp().summary.cycle_not_followed());
  // DP holds the SOC where it started.
  EXPECT_NEAR(dp().summary.final_soc_pct(), 30.0, 0.1);
}

// Nobody beats the optimum: SOC-corrected fuel at least DP's (charge-sustaining), and
// fuel at least DP's re-solved to the controller's own final SOC. A run that did not
// follow the cycle drove a different (easier) trip and is not comparable: the table
// flags it in its "followed" column.
TEST_F(RankWltc, NoControllerBeatsTheOptimum) {
  const double dp_corrected = dp().summary.fuel_soc_corrected_l_per_100km();
  for (const auto& r : *rows_) {
    if (r.controller == "dp" || r.status != "ok" || r.summary.cycle_not_followed()) continue;
    EXPECT_GE(r.summary.fuel_soc_corrected_l_per_100km(), dp_corrected * (1 - kModelMismatch_pct / 100))
        << r.controller << " below the DP optimum on SOC-corrected fuel";
    ASSERT_TRUE(r.has_same_soc) << r.controller;
    EXPECT_GE(r.gap_same_final_soc_pct, -kModelMismatch_pct) << r.controller << " below DP at its own final SOC";
  }
}

// The CSV has a header with units and one line per row, with the gap columns filled.
TEST_F(RankWltc, CsvHasOneLinePerControllerWithGaps) {
  const std::string csv = rank_csv(*rows_);
  EXPECT_EQ(csv.rfind("cycle,controller,status,fuel_L_per_100km,", 0), 0u);
  EXPECT_NE(csv.find("gap_same_final_soc_pct"), std::string::npos);
  size_t lines = 0;
  for (char c : csv) lines += c == '\n';
  EXPECT_EQ(lines, rows_->size() + 1);
  const std::string table = rank_table(*rows_);
  for (const auto& r : *rows_) EXPECT_NE(table.find(r.controller), std::string::npos);
}

// Bad command lines are configuration errors (exit status 2), before anything runs.
TEST(RankCommand, RejectsBadArguments) {
  EXPECT_THROW(rank_command({}), Error);
  EXPECT_THROW(rank_command({"wltc_class3b", "--soc", "150"}), Error);
  EXPECT_THROW(rank_command({"wltc_class3b", "--bogus"}), Error);
  EXPECT_THROW(rank_command({"no_such_cycle"}), Error);
  EXPECT_THROW(rank_command({"wltc_class3b", "--repeat", "0"}), Error);
  EXPECT_THROW(rank_command({"wltc_class3b", "--repeat", "1,,2"}), Error);
  EXPECT_THROW(rank_command({"wltc_class3b", "--final-soc", "-1"}), Error);
  EXPECT_THROW(rank_command({"--scenario", "/no/such/scenario.pbtxt"}), Error);
}

// The command line is parsed in one place into the request the ranking runs.
TEST(RankCommand, ParsesTripLengthsTargetAndScenario) {
  std::string out;
  bool help = true;
  const RankRequest r = parse_rank_args(
      {"udds", "--scenario", "base.pbtxt", "--soc", "90", "--repeat", "1,2,4", "--final-soc", "25", "--out", "r.csv"},
      &out, &help);
  EXPECT_FALSE(help);
  EXPECT_EQ(out, "r.csv");
  EXPECT_EQ(r.cycles, std::vector<std::string>{"udds"});
  EXPECT_EQ(r.scenario_path, "base.pbtxt");
  EXPECT_TRUE(r.has_initial_soc);
  EXPECT_DOUBLE_EQ(r.initial_soc_pct, 90);
  EXPECT_EQ(r.repeats, (std::vector<uint32_t>{1, 2, 4}));
  EXPECT_TRUE(r.has_final_soc);
  EXPECT_DOUBLE_EQ(r.final_soc_pct, 25);
  // A base scenario alone names the cycle.
  EXPECT_NO_THROW(parse_rank_args({"--scenario", "base.pbtxt"}, &out, &help));
  parse_rank_args({"--help"}, &out, &help);
  EXPECT_TRUE(help);
  // The help names every option the parser takes.
  for (const char* option : {"--scenario", "--vehicle", "--soc", "--repeat", "--final-soc", "--no-same-soc", "--out"}) {
    EXPECT_NE(std::string(rank_usage()).find(option), std::string::npos) << option;
  }
}

// A base scenario in the cold with a heater's load: the conditions every run gets.
std::string cold_base(const testing::TempDir& dir, double ambient_C) {
  return dir.write("base.pbtxt",
                   "name: \"cold\"\n"
                   "vehicle_file: \"" +
                       testing::source_path("plant/data/vehicles/outlander_phev_2019.pbtxt") +
                       "\"\n"
                       "cycle { library: \"tsdc_trip42648_grade\" }\n"
                       "initial_soc_pct: 50\n"
                       "ambient_temperature_C: " +
                       std::to_string(ambient_C) +
                       "\n"
                       "auxiliary_load_W: 1500\n"
                       "controller { name: \"cdcs\" }\n");
}

// DP is a bound at the same final SOC: a controller may sit below it only by the DP's
// model-vs-plant and grid error (issue 11: 0.5 %).
constexpr double kDpTolerance_pct = 0.5;

// The shape of a ranking on two blended trips (the TSDC hills twice and three times from
// 30 % to 22 %, ~1.1 kWh for 7-10 km: the engine must help), at 5 degC with 1.5 kW of
// auxiliaries from a base scenario: one row per controller and trip, DP on its target,
// no controller below DP at its own final SOC, off-target rows marked.
TEST(RankBlended, TwoTripsFromABaseScenario) {
  testing::TempDir dir;
  RankRequest r;
  r.scenario_path = cold_base(dir, 5);
  r.has_initial_soc = true;
  r.initial_soc_pct = 30;
  r.repeats = {2, 3};
  r.has_final_soc = true;
  r.final_soc_pct = 22;
  const std::vector<RankRow> rows = rank_controllers(r);
  std::size_t controllers = 0;
  for (const auto& n : energy_manager_names()) controllers += n != "ev";
  ASSERT_EQ(rows.size(), 2 * controllers);
  for (const std::string trip : {"tsdc_trip42648_grade_x2", "tsdc_trip42648_grade_x3"}) {
    std::size_t n = 0;
    for (const auto& row : rows) n += row.cycle == trip;
    EXPECT_EQ(n, controllers) << trip;
  }
  bool any_off = false;
  for (const auto& row : rows) {
    ASSERT_EQ(row.status, "ok") << row.cycle << " " << row.controller;
    EXPECT_DOUBLE_EQ(row.target_soc_pct, 22);
    EXPECT_EQ(row.on_target, std::fabs(row.summary.final_soc_pct() - 22) <= kRankSocTolerance_pct) << row.controller;
    any_off |= !row.on_target;
    if (row.controller == "dp") {
      EXPECT_NEAR(row.summary.final_soc_pct(), 22, kDpLandingTolerance_pct) << row.cycle;
      EXPECT_GT(row.summary.fuel_l_per_100km(), 0) << row.cycle << ": not a blended trip";
      continue;
    }
    if (row.summary.cycle_not_followed()) continue;
    ASSERT_TRUE(row.has_same_soc) << row.cycle << " " << row.controller;
    EXPECT_GE(row.gap_same_final_soc_pct, -kDpTolerance_pct) << row.cycle << " " << row.controller;
  }
  const std::string table = rank_table(rows);
  EXPECT_EQ(any_off, table.find(" *") != std::string::npos);
  const std::string csv = rank_csv(rows);
  EXPECT_NE(csv.find("target_soc_pct,final_soc_on_target"), std::string::npos);
  EXPECT_NE(csv.find(any_off ? ",false\n" : ",true\n"), std::string::npos);
}

// Nobody beats DP at its own final SOC over a small grid of ambient x start SOC on a
// blended trip (the TSDC hills twice, 8 points of depletion asked), heater or air
// conditioning on.
TEST(RankBlended, NoControllerBelowDpAcrossAmbientAndStartSoc) {
  for (double ambient_C : {-10.0, 40.0}) {
    for (double start_pct : {35.0, 60.0}) {
      testing::TempDir dir;
      RankRequest r;
      r.scenario_path = cold_base(dir, ambient_C);
      r.has_initial_soc = true;
      r.initial_soc_pct = start_pct;
      r.repeats = {2};
      r.has_final_soc = true;
      r.final_soc_pct = start_pct - 8;
      for (const auto& row : rank_controllers(r)) {
        ASSERT_EQ(row.status, "ok") << row.controller;
        if (row.controller == "dp") {
          EXPECT_NEAR(row.summary.final_soc_pct(), r.final_soc_pct, kDpLandingTolerance_pct)
              << ambient_C << " " << start_pct;
          continue;
        }
        EXPECT_FALSE(row.summary.cycle_not_followed()) << row.controller << " " << ambient_C << " " << start_pct;
        ASSERT_TRUE(row.has_same_soc) << row.controller;
        EXPECT_GE(row.gap_same_final_soc_pct, -kDpTolerance_pct)
            << row.controller << " " << ambient_C << " " << start_pct;
      }
    }
  }
}

}  // namespace
}  // namespace phevsim
