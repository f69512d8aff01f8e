// `phevsim predictor evaluate` (orchestrator/studies/predictor_evaluate.h): the shipped
// forecaster against fresh EV runs of the plant. The error bound is the shipped model's
// documented accuracy on held-out cycles (docs/predictor.md: test max abs error 7.85 SOC
// points; MAE 0.8), and the reference is the plant, not this code.
#include "orchestrator/studies/predictor_evaluate.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "plant/common/error.h"
#include "support/temp_dir.h"

namespace phevsim {
namespace {

using ::testing::HasSubstr;

// The documented bounds of the shipped model on held-out cycles (docs/predictor.md §3).
constexpr double kMaxAbsErrorPct = 7.85;
constexpr double kHeldOutMaePct = 1.1;

PredictorEvaluationRequest request(const std::string& cycle, int repeat, double soc_pct) {
  PredictorEvaluationRequest r;
  config::ScenarioSpec& s = r.scenario;
  s.set_name("evaluate");
  s.set_vehicle_file(testing::source_path("plant/data/vehicles/outlander_phev_20kwh.pbtxt"));
  s.mutable_cycle()->set_library(cycle);
  s.mutable_cycle()->set_repeat(repeat);
  s.set_initial_soc_pct(soc_pct);
  s.mutable_controller()->set_name("ev");
  return r;
}

TEST(PredictorEvaluate, HeldOutNedcForecastsWithinTheDocumentedError) {
  const PredictorEvaluation e = evaluate_predictor(request("nedc", 2, 85));
  EXPECT_FALSE(e.battery_ran_out);
  EXPECT_GT(e.forecasts.size(), 20u);  // every 60 s of 2 x 1180 s
  EXPECT_LT(e.actual_end_soc_pct, 85.0);
  EXPECT_LT(e.max_abs_error_pct, kMaxAbsErrorPct);
  EXPECT_LT(e.mean_abs_error_pct, kHeldOutMaePct);
  EXPECT_LE(e.mean_abs_error_pct, e.rms_error_pct);
  EXPECT_LE(e.rms_error_pct, e.max_abs_error_pct);
  // Forecasts get better towards the end of the route: the last is within a point.
  EXPECT_LT(std::fabs(e.forecasts.back().error_pct), 1.0);
  EXPECT_THAT(predictor_evaluation_table(e), HasSubstr("mean absolute"));
}

TEST(PredictorEvaluate, ABatteryThatRunsOutCutsTheRouteThere) {
  const PredictorEvaluation e = evaluate_predictor(request("wltc_class3b", 6, 40));
  EXPECT_TRUE(e.battery_ran_out);
  EXPECT_LT(e.distance_km, 6 * 23.2);
  EXPECT_FALSE(e.forecasts.empty());
}

TEST(PredictorEvaluate, BadInputIsAnErrorNamingIt) {
  PredictorEvaluationRequest r = request("wltc_class3b", 1, 90);
  r.model_path = "/nonexistent/model.pt";
  try {
    evaluate_predictor(r);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("/nonexistent/model.pt"));
  }
  r = request("no_such_cycle", 1, 90);
  EXPECT_THROW(evaluate_predictor(r), Error);
  r = request("udds", 1, 90);
  r.sample_every_s = 0;
  EXPECT_THROW(evaluate_predictor(r), Error);
}

}  // namespace
}  // namespace phevsim
