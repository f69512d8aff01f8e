// The paper's controller (section 4): the EV-mode SOC forecaster (SocPredictor) gives
// SOC_pred, the SOC the battery would have at the end of the trip if the rest were
// driven in EV mode; a fuzzy engine (fuzzylite, rules in an .fll file read at run
// time) chooses the operating mode from speed, SOC, SOC_pred and required power;
// dwell time and hysteresis keep the mode from chattering; inside the chosen mode the
// power split is the candidate of least equivalent fuel (controller/power_split.h,
// costed with the plant's own plan_powertrain()), with an equivalence factor set by
// how much of the EV charge the rest of the trip needs (SOC - SOC_pred) the battery
// holds above the final SOC target.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "controller/energy_manager.h"
#include "controller/power_split.h"
#include "controller/soc_predictor.h"

namespace fl {
class Engine;
class InputVariable;
class OutputVariable;
class Term;
}  // namespace fl

namespace phevsim {

// The shipped rule file, relative to the data root (plant/common/data_root.h).
constexpr const char* kDefaultFuzzyRulesPath = "controller/data/fuzzy_mode.fll";
std::string default_fuzzy_rules_path();

// Activation of each mode's output term after one inference, 0..1, indexed by Mode.
struct ModeActivation {
  std::array<double, kModeCount> degree{};
  Mode best = Mode::kEv;  // the most activated mode (kEv when no rule fired)
  double crisp = 0;       // the defuzzified output value (diagnostic)
};

// The fuzzy mode selector. The .fll file must define input variables speed_kmh,
// soc_pct, soc_pred_pct and power_kW, and an output variable `mode` with the terms
// EV, SERIES, PARALLEL and ENGINE; any membership functions, rules and operators
// fuzzylite accepts. The mode is read from the activation degree of each output term
// (winner takes all); the defuzzifier only has to make the engine valid.
class FuzzyModeSelector {
 public:
  // Loads and checks the file; a missing, malformed or incomplete file throws
  // Error(kConfig) naming the file, with fuzzylite's message.
  explicit FuzzyModeSelector(const std::string& fll_path);
  ~FuzzyModeSelector();
  FuzzyModeSelector(const FuzzyModeSelector&) = delete;
  FuzzyModeSelector& operator=(const FuzzyModeSelector&) = delete;

  // One inference. Inputs outside a variable's range are held at its edge. No
  // allocation: the constructor reserved the room fuzzylite's process() fills.
  ModeActivation evaluate(double speed_kmh, double soc_pct, double soc_pred_pct, double power_kW);

  std::size_t rule_count() const;  // over all rule blocks
  std::size_t input_count() const;
  const fl::Engine& engine() const { return *engine_; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::unique_ptr<fl::Engine> engine_;
  fl::InputVariable* speed_ = nullptr;
  fl::InputVariable* soc_ = nullptr;
  fl::InputVariable* soc_pred_ = nullptr;
  fl::InputVariable* power_ = nullptr;
  fl::OutputVariable* mode_ = nullptr;
  std::array<const fl::Term*, kModeCount> terms_{};
};

// Where SOC_pred comes from: the trained model in production, a fixed or scripted
// value in unit tests.
class EvSocForecaster {
 public:
  virtual ~EvSocForecaster() = default;
  // SOC (%) at the end of the route in EV mode. No allocation.
  virtual double predict_end_soc_pct(const PredictorInput& x) const = 0;
};
// The trained model file (`phevsim predictor train`); throws Error(kInput) naming it.
std::unique_ptr<EvSocForecaster> load_soc_forecaster(const std::string& model_path);

struct FuzzyMlParams {
  std::string rules_file;  // absolute or relative to the working directory
  double forecast_interval_s = 1.0;
  bool route_known = true;
  double declared_trip_distance_m = 0;  // used when the route is not known (0: TripInfo's)
  double min_mode_dwell_s = 5.0;
  double mode_hysteresis = 0.1;  // activation degree
  double final_soc_target_pct = 25;
  double recent_window_s = 600;
  double charge_ceiling_soc_pct = 80;
  double max_charge_power_W = 30e3;  // most engine charging of a traction step
  // Equivalence factor s (fuel power per battery power) of the in-mode split:
  //   x = clamp((SOC - final target) / max(SOC - SOC_pred, min_ev_need_pct), -1, 1)
  //   s = sustain_equivalence_factor - (sustain_equivalence_factor - min_equivalence_factor) x
  // x is the share of the rest of the trip's EV charge need that the battery holds above
  // the target: 1 (it lasts) -> battery energy is cheap (min); 0 (at the target) -> the
  // charge-sustaining value; < 0 (below the target) -> dearer, the engine charges.
  double sustain_equivalence_factor = 2.5;
  double min_equivalence_factor = 2.0;
  double min_ev_need_pct = 3.0;  // floor of SOC - SOC_pred near the trip's end, SOC points
  int series_power_levels = PowerSplit::kDefaultSeriesLevels;
  int parallel_torque_levels = PowerSplit::kDefaultParallelLevels;
};

class FuzzyMlManager final : public EnergyManager {
 public:
  // `vehicle` outlives the manager. Throws Error(kConfig) for a bad rule file.
  FuzzyMlManager(const FuzzyMlParams& params, const VehicleParams& vehicle,
                 std::unique_ptr<EvSocForecaster> forecaster);
  const char* name() const override { return "fuzzy_ml"; }
  // Builds the route index (route known) or the recent-past window; allocates.
  void reset(const TripInfo& trip) override;
  Command update(const Measurement& m) override;

  // Diagnostics of the last update (tests, traces).
  double soc_pred_pct() const { return soc_pred_pct_; }
  const ModeActivation& activation() const { return activation_; }
  Mode mode() const { return mode_; }
  // Battery charging power of the last command as delivered (engine-on modes), W >= 0.
  double charge_request_W() const { return charge_W_; }
  // Equivalence factor of the last update (see FuzzyMlParams).
  double equivalence_factor() const { return s_; }
  // The equivalence factor at a SOC and forecast (pure; for tests).
  double equivalence_factor(double soc_pct, double soc_pred_pct) const;
  FuzzyModeSelector& selector() { return selector_; }

 private:
  // Recent-past window (route not known): sums over one bin of time.
  struct Bin {
    double duration_s = 0, distance_m = 0, pke_m2ps2 = 0, accel_sq_sum = 0, samples = 0;
    double stop_time_s = 0, stops = 0, gain_m = 0, loss_m = 0, max_speed_mps = 0;
  };
  void record_past(const Measurement& m);
  RouteFeatures route_ahead(const Measurement& m) const;
  void forecast(const Measurement& m);
  bool ev_feasible(const Measurement& m) const;
  double ceiling_factor(const Measurement& m) const;

  FuzzyMlParams params_;
  const VehicleParams& vehicle_;
  PowerSplit split_;
  FuzzyModeSelector selector_;
  std::unique_ptr<EvSocForecaster> forecaster_;

  // Trip.
  TripInfo trip_;
  std::unique_ptr<RouteFeatureIndex> route_index_;
  double trip_distance_m_ = 0;
  std::vector<Bin> bins_;
  std::size_t bin_index_ = 0;
  uint64_t bin_start_ns_ = 0;
  bool have_previous_ = false;
  Measurement previous_{};

  // Decisions.
  uint64_t forecast_interval_ns_ = 0, next_forecast_ns_ = 0;
  double soc_pred_pct_ = 0, remaining_s_ = 0;
  Mode mode_ = Mode::kEv;
  uint64_t mode_since_ns_ = 0;
  ModeActivation activation_;
  double charge_W_ = 0;
  double s_ = 0;
};

}  // namespace phevsim
