// `phevsim predictor evaluate`: the EV-mode SOC forecaster (controller/soc_predictor.h)
// against the plant itself. The scenario's cycle is driven in EV mode by the plant from
// its start state; at every sample point along the way the forecaster is given the rest
// of the route and the state measured there, and its forecast of the end SOC is
// compared with the SOC the plant reached at the end (or, when the battery reached its
// floor first, the SOC at the last step driven, with the route cut there: the question
// the forecaster answers for a route that ends at that point).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "scenario.pb.h"

namespace phevsim {

struct PredictorEvaluationRequest {
  // The conditions: vehicle, cycle (library, CSV or constant speed, with repeat),
  // initial SOC and SOH, ambient, payload, auxiliary load. The controller is ignored: the
  // run is in EV mode. Validated as a scenario file is.
  config::ScenarioSpec scenario;
  std::string where = "(predictor evaluate)";  // names the scenario in errors
  std::string model_path;                      // empty: the shipped model
  double sample_every_s = 60;                  // forecasts are compared every this far
};

struct PredictorForecast {
  double time_s = 0;
  double distance_km = 0;
  double soc_pct = 0;  // measured at this point
  double forecast_end_soc_pct = 0;
  double error_pct = 0;  // forecast - actual end SOC, SOC points
};

struct PredictorEvaluation {
  std::string cycle;
  double distance_km = 0;  // of the route compared against
  double actual_end_soc_pct = 0;
  bool battery_ran_out = false;  // the plant reached the SOC floor before the cycle's end
  std::vector<PredictorForecast> forecasts;
  double mean_abs_error_pct = 0, rms_error_pct = 0, max_abs_error_pct = 0, bias_pct = 0;
};

// Throws Error(kConfig / kInput) for a bad scenario or model file.
PredictorEvaluation evaluate_predictor(const PredictorEvaluationRequest& request);
// The printed report: one line per forecast and the error statistics.
std::string predictor_evaluation_table(const PredictorEvaluation& e);

}  // namespace phevsim
