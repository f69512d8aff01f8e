// The fuzzy mode selector (shipped .fll) and the fuzzy_ml manager with a fixed
// forecast (SOC_pred) in place of the trained model.
#include "controller/fuzzy_ml.h"

#include <fl/Headers.h>
#include <gtest/gtest.h>

#include "plant/common/error.h"
#include "scenario.pb.h"
#include "support/temp_dir.h"
#include "support/vehicle_files.h"

namespace phevsim {
namespace {

constexpr double kDt_s = 0.1;
constexpr uint64_t kStep_ns = 100000000;
constexpr double kKmh = 1 / 3.6;

std::string shipped_rules() { return testing::source_path(kDefaultFuzzyRulesPath); }

// ---------------------------------------------------------------- the rule file

TEST(FuzzyRules, ShippedFileHas30RulesOverTheFourInputs) {
  FuzzyModeSelector selector(shipped_rules());
  EXPECT_EQ(selector.rule_count(), 30u);
  ASSERT_EQ(selector.input_count(), 4u);
  const fl::Engine& e = selector.engine();
  std::string status;
  EXPECT_TRUE(e.isReady(&status)) << status;
  for (const char* name : {"speed_kmh", "soc_pct", "soc_pred_pct", "power_kW"})
    EXPECT_TRUE(e.hasInputVariable(name)) << name;
  // Triangular membership functions on every input (paper section 4).
  for (std::size_t i = 0; i < e.numberOfInputVariables(); ++i) {
    const fl::InputVariable* v = e.getInputVariable(i);
    for (std::size_t t = 0; t < v->numberOfTerms(); ++t)
      EXPECT_EQ(v->getTerm(t)->className(), "Triangle") << v->getName();
  }
  // Every rule uses only those inputs and names a mode.
  std::size_t rules = 0;
  for (std::size_t b = 0; b < e.numberOfRuleBlocks(); ++b) {
    for (std::size_t r = 0; r < e.getRuleBlock(b)->numberOfRules(); ++r, ++rules) {
      EXPECT_TRUE(e.getRuleBlock(b)->getRule(r)->isLoaded());
    }
  }
  EXPECT_EQ(rules, 30u);
}

// Regenerative braking: negative power is EV at any speed and charge.
TEST(FuzzyRules, NegativePowerIsEv) {
  FuzzyModeSelector selector(shipped_rules());
  for (double speed : {5.0, 30.0, 60.0, 100.0, 140.0}) {
    for (double soc : {12.0, 25.0, 50.0, 90.0}) {
      for (double pred : {0.0, 30.0, 80.0}) {
        for (double power : {-0.5, -5.0, -30.0, -90.0}) {
          EXPECT_EQ(selector.evaluate(speed, soc, pred, power).best, Mode::kEv)
              << speed << " km/h, SOC " << soc << ", pred " << pred << ", " << power << " kW";
        }
      }
    }
  }
}

// Depletion: SOC 20 % at 120 km/h (and a forecast no better) is never EV.
TEST(FuzzyRules, LowSocAtHighwaySpeedIsNotEv) {
  FuzzyModeSelector selector(shipped_rules());
  for (double pred : {0.0, 10.0, 20.0}) {
    for (double power : {5.0, 15.0, 25.0, 40.0, 60.0, 100.0}) {
      EXPECT_NE(selector.evaluate(120, 20, pred, power).best, Mode::kEv) << pred << " " << power;
    }
  }
}

// Prioritise EV: high SOC, urban speed, low power.
TEST(FuzzyRules, HighSocUrbanLowPowerIsEv) {
  FuzzyModeSelector selector(shipped_rules());
  for (double pred : {0.0, 40.0, 85.0}) EXPECT_EQ(selector.evaluate(30, 90, pred, 10).best, Mode::kEv) << pred;
}

// Power delivery: a demand above what the battery should give alone is parallel
// where the clutch can close.
TEST(FuzzyRules, VeryHighPowerIsParallelAtSpeed) {
  FuzzyModeSelector selector(shipped_rules());
  for (double soc : {20.0, 50.0, 90.0}) EXPECT_EQ(selector.evaluate(90, soc, 40, 120).best, Mode::kParallel) << soc;
}

TEST(FuzzyRules, MissingFileIsAConfigErrorNamingIt) {
  const std::string path = "/nonexistent/dir/rules.fll";
  try {
    FuzzyModeSelector selector(path);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kConfig);
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

TEST(FuzzyRules, MalformedFileIsAConfigErrorWithFuzzyliteMessage) {
  testing::TempDir dir;
  const std::string garbage = dir.write("garbage.fll", "Engine: x\nInputVariable: speed_kmh\n  term: A Wibble 1 2 3\n");
  const std::string text = testing::read_text(shipped_rules());
  // A rule naming a variable that does not exist.
  std::string bad_rule = text;
  bad_rule.replace(bad_rule.find("if power_kW is NEGATIVE then"), 28, "if pedal is NEGATIVE then");
  const std::string unknown_variable = dir.write("bad_rule.fll", bad_rule);
  // No output term for ENGINE.
  std::string no_engine = text;
  no_engine.replace(no_engine.find("term: ENGINE"), 12, "term: ICE");
  const std::string missing_term = dir.write("missing_term.fll", no_engine);
  for (const std::string& path : {garbage, unknown_variable, missing_term}) {
    try {
      FuzzyModeSelector selector(path);
      FAIL() << "no error for " << path;
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kConfig);
      const std::string what = e.what();
      EXPECT_NE(what.find(path), std::string::npos) << what;
      EXPECT_GT(what.size(), path.size() + 20) << what;  // says what is wrong
    }
  }
}

// The file is read at run time: an edited copy changes the decision without a rebuild.
TEST(FuzzyRules, EditedFileIsUsed) {
  testing::TempDir dir;
  std::string text = testing::read_text(shipped_rules());
  for (std::size_t at = text.find("then mode is EV"); at != std::string::npos; at = text.find("then mode is EV", at)) {
    text.replace(at, 15, "then mode is SERIES");
  }
  FuzzyModeSelector selector(dir.write("no_ev.fll", text));
  EXPECT_EQ(selector.evaluate(30, 90, 50, 10).best, Mode::kSeries);
}

// ---------------------------------------------------------------- the manager

class FixedForecaster final : public EvSocForecaster {
 public:
  explicit FixedForecaster(double soc_pct, int* calls = nullptr, PredictorInput* last = nullptr)
      : soc_pct_(soc_pct), calls_(calls), last_(last) {}
  double predict_end_soc_pct(const PredictorInput& x) const override {
    if (calls_) ++*calls_;
    if (last_) *last_ = x;
    return soc_pct_;
  }

 private:
  double soc_pct_;
  int* calls_;
  PredictorInput* last_;
};

using Fixture = testing::VehicleAtRest;
Fixture load(double soc_pct) { return testing::vehicle_2019_at_rest(soc_pct); }

Measurement at(const Fixture& f, uint64_t k, double speed_kmh, double power_kW, double soc_pct) {
  Measurement m;
  const double v = speed_kmh * kKmh;
  m.step = k;
  m.time_ns = k * kStep_ns;
  m.speed_mps = v;
  m.target_speed_mps = v;
  m.distance_m = v * k * kDt_s;
  m.wheel_speed_radps = v / f.params.wheel_radius_m;
  m.wheel_power_demand_W = power_kW * 1e3;
  m.wheel_force_demand_N = v > 0 ? m.wheel_power_demand_W / v : 0;
  m.soc_pct = soc_pct;
  const BatteryLimits limits = battery_limits(f.params.battery, f.state.battery, kDt_s);
  m.max_discharge_power_W = limits.max_discharge_power_W;
  m.max_charge_power_W = limits.max_charge_power_W;
  m.auxiliary_load_W = f.params.auxiliary_load_W;
  return m;
}

FuzzyMlParams params(double dwell_s = 5) {
  FuzzyMlParams p;
  p.rules_file = shipped_rules();
  p.min_mode_dwell_s = dwell_s;
  p.route_known = false;
  p.declared_trip_distance_m = 50e3;
  return p;
}

// SOC_pred matters: at 20 % SOC in town, a forecast that the battery lasts keeps EV;
// a forecast of depletion runs the engine (series), and with the SOC as far below the
// final target as the rest of the trip needs, battery energy is dear: it charges.
TEST(FuzzyMl, ForecastDecidesBetweenEvAndSeries) {
  Fixture f = load(20);
  for (double pred : {60.0, 0.0}) {
    FuzzyMlParams p = params(0);
    p.final_soc_target_pct = 40;
    FuzzyMlManager fz(p, f.params, std::make_unique<FixedForecaster>(pred));
    fz.reset(TripInfo{50e3, 3600, nullptr});
    Command c;
    for (uint64_t k = 0; k < 100; ++k) c = fz.update(at(f, k, 25, 6, 20));
    if (pred > 50) {
      EXPECT_EQ(c.mode, Mode::kEv);
    } else {
      EXPECT_EQ(c.mode, Mode::kSeries);
      EXPECT_GT(fz.equivalence_factor(), p.sustain_equivalence_factor);
      EXPECT_GT(fz.charge_request_W(), 0.0);  // far below the final target: charges
    }
  }
}

// Dwell: the mode changes at most once per min_mode_dwell_s, however the inputs swing
// (demand swinging between braking and cruising at a low forecast).
TEST(FuzzyMl, ModeChangesRespectTheDwellTime) {
  Fixture f = load(18);
  const double dwell_s = 5;
  FuzzyMlManager fz(params(dwell_s), f.params, std::make_unique<FixedForecaster>(0.0));
  fz.reset(TripInfo{50e3, 3600, nullptr});
  Mode last = Mode::kEv;
  double last_change_s = -1e9;
  int changes = 0;
  for (uint64_t k = 0; k < 1200; ++k) {
    const double power_kW = (k / 7) % 2 == 0 ? -20.0 : 15.0;  // flips every 0.7 s
    const Command c = fz.update(at(f, k, 40, power_kW, 18));
    if (fz.mode() != last) {
      const double t = k * kDt_s;
      EXPECT_GE(t - last_change_s, dwell_s - 1e-9) << "at " << t << " s";
      last_change_s = t;
      last = fz.mode();
      ++changes;
    }
    (void)c;
  }
  EXPECT_GT(changes, 0);
}

// Without dwell the same swings would change the mode far more often: the dwell is
// what holds it.
TEST(FuzzyMl, WithoutDwellTheModeFollowsTheSwings) {
  Fixture f = load(18);
  FuzzyMlParams p = params(0);
  p.mode_hysteresis = 0;
  FuzzyMlManager fz(p, f.params, std::make_unique<FixedForecaster>(0.0));
  fz.reset(TripInfo{50e3, 3600, nullptr});
  int changes = 0;
  Mode last = Mode::kEv;
  for (uint64_t k = 0; k < 1200; ++k) {
    fz.update(at(f, k, 40, (k / 7) % 2 == 0 ? -20.0 : 15.0, 18));
    if (fz.mode() != last) ++changes;
    last = fz.mode();
  }
  EXPECT_GT(changes, 1200 / 7 / 2);
}

// The forecaster is asked once per forecast interval, with the distance still to
// drive (route not known: declared distance minus distance driven).
TEST(FuzzyMl, ForecastEveryIntervalWithTheRemainingDistance) {
  Fixture f = load(80);
  int calls = 0;
  PredictorInput last{};
  FuzzyMlParams p = params();
  p.forecast_interval_s = 1.0;
  FuzzyMlManager fz(p, f.params, std::make_unique<FixedForecaster>(50, &calls, &last));
  fz.reset(TripInfo{0, 0, nullptr});
  Measurement m;
  for (uint64_t k = 0; k < 100; ++k) fz.update(m = at(f, k, 50, 8, 80));
  EXPECT_EQ(calls, 10);
  const double forecast_at_m = at(f, 90, 50, 8, 80).distance_m;  // last forecast at k = 90
  EXPECT_NEAR(last[0], p.declared_trip_distance_m - forecast_at_m, 1e-6);
  EXPECT_NEAR(last[kPredictorSocFeature], 80, 1e-12);
}

// Route known: the features are those of the route still ahead.
TEST(FuzzyMl, RouteKnownForecastsTheRouteAhead) {
  Fixture f = load(80);
  const SampledCycle route = sample_cycle(constant_speed_cycle(60, 600, 1.0), kStep_ns);
  PredictorInput last{};
  FuzzyMlParams p = params();
  p.route_known = true;
  FuzzyMlManager fz(p, f.params, std::make_unique<FixedForecaster>(50, nullptr, &last));
  fz.reset(TripInfo{route.distance_m.back(), 600, &route});
  fz.update(at(f, 0, 0, 0, 80));
  EXPECT_NEAR(last[0], route.distance_m.back(), 1e-6);
  fz.update(at(f, 3000, 60, 8, 80));  // half way in time
  EXPECT_NEAR(last[0], route.distance_m.back() - route.distance_m[3000], 1e-6);
}


// The equivalence factor follows the forecast: the more of the rest of the trip's EV
// charge need the battery holds above the target, the cheaper battery energy; below
// the target it is dearer than at it.
TEST(FuzzyMl, EquivalenceFactorFollowsTheForecast) {
  Fixture f = load(50);
  FuzzyMlParams p = params();
  p.final_soc_target_pct = 30;
  FuzzyMlManager fz(p, f.params, std::make_unique<FixedForecaster>(0.0));
  double previous = 1e9;
  for (double pred : {0.0, 10.0, 20.0, 30.0, 40.0}) {  // SOC 50 %: need 50, 40, ... 10 points
    const double s = fz.equivalence_factor(50, pred);
    EXPECT_LE(s, previous) << pred;
    previous = s;
  }
  EXPECT_NEAR(fz.equivalence_factor(50, 30), p.min_equivalence_factor, 1e-12);  // lasts the trip
  EXPECT_NEAR(fz.equivalence_factor(30, 10), p.sustain_equivalence_factor, 1e-12);  // at the target
  EXPECT_GT(fz.equivalence_factor(25, 5), p.sustain_equivalence_factor);  // below it
}

}  // namespace
}  // namespace phevsim
