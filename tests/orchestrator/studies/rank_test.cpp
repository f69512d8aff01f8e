// `phevsim rank`: every controller against the DP optimum on WLTC, charge-sustaining
// from 30 %. The optimum is a bound: a controller below it means a bug (in it, in the
// DP, or in the comparison).
#include "orchestrator/studies/rank.h"

#include <cmath>
#include <string>

#include <gtest/gtest.h>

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
}

}  // namespace
}  // namespace phevsim
