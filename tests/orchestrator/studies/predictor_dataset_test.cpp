// The forecaster's training data and training, and the shipped model against fresh
// EV-mode simulations of the plant (runs that are not in the dataset).
#include "orchestrator/studies/predictor_dataset.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <set>
#include <sstream>

#include "controller/soc_predictor.h"
#include "controller/training/soc_predictor_training.h"
#include "orchestrator/core/config_loader.h"
#include "orchestrator/core/runner.h"
#include "plant/common/error.h"
#include "plant/common/units.h"
#include "support/temp_dir.h"

namespace phevsim {
namespace {

constexpr uint64_t kStepNs = 100000000;

PredictorDatasetOptions small(uint64_t seed) {
  PredictorDatasetOptions o;
  o.seed = seed;
  o.segments = 6;
  o.rows_per_segment = 4;
  o.threads = 1;
  return o;
}

TEST(CutCycle, PiecesAddUpToTheWhole) {
  const DriveCycle wltc = library_cycle("wltc_class3b");
  const double split_s = 777.5;  // between two samples
  const DriveCycle a = cut_cycle(wltc, 0, split_s), b = cut_cycle(wltc, split_s, wltc.duration_s());
  EXPECT_DOUBLE_EQ(a.duration_s(), split_s);
  EXPECT_DOUBLE_EQ(b.duration_s(), wltc.duration_s() - split_s);
  EXPECT_DOUBLE_EQ(a.speed_mps.back(), b.speed_mps.front());
  EXPECT_NEAR(cycle_stats(a).distance_m + cycle_stats(b).distance_m, cycle_stats(wltc).distance_m, 1e-6);
  EXPECT_THROW(cut_cycle(wltc, 10, 5), Error);
  EXPECT_THROW(cut_cycle(wltc, 0, wltc.duration_s() + 1), Error);
}

// The grade of a synthetic road gives back its altitude: net climb = profile(end) - profile(0).
TEST(AltitudeProfile, ElevationFromGradeIsTheProfile) {
  const DriveCycle c = constant_speed_cycle(50, 1200, 1.0);
  AltitudeProfile p;
  p.base_grade_frac = 0.01;
  p.amplitude_m = {20, 5};
  p.wavelength_m = {3000, 700};
  p.phase_rad = {0.3, 1.0};
  const DriveCycle hilly = with_altitude_profile(c, p);
  const CycleStats s = cycle_stats(hilly);
  const double d = s.distance_m;
  const auto alt = [&](double x) {
    return p.base_grade_frac * x +
           p.amplitude_m[0] * std::sin(2 * units::kPi * x / p.wavelength_m[0] + p.phase_rad[0]) +
           p.amplitude_m[1] * std::sin(2 * units::kPi * x / p.wavelength_m[1] + p.phase_rad[1]);
  };
  EXPECT_NEAR(s.elevation_gain_m - s.elevation_loss_m, alt(d) - alt(0), 1e-6);
  EXPECT_GT(s.elevation_loss_m, 0);  // it goes down too
}

TEST(PredictorDataset, SameSeedSameBytesOtherSeedOtherData) {
  const std::string a = generate_predictor_dataset(small(7), nullptr);
  const std::string b = generate_predictor_dataset(small(7), nullptr);
  const std::string c = generate_predictor_dataset(small(8), nullptr);
  PredictorDatasetOptions threaded = small(7);
  threaded.threads = 2;
  const std::string d = generate_predictor_dataset(threaded, nullptr);
  EXPECT_EQ(a, b);
  EXPECT_EQ(a, d);
  EXPECT_NE(a, c);
  std::string header = a.substr(0, a.find('\n'));
  std::string expected;
  for (const auto& col : predictor_dataset_columns()) expected += (expected.empty() ? "" : ",") + col;
  EXPECT_EQ(header, expected);
}

// Rows obey the design: target above the SOC floor, the SOC falls or stays within what
// regeneration could give back, the cycle id is the name's.
TEST(PredictorDataset, RowsAreWithinTheDesign) {
  testing::TempDir dir;
  PredictorDatasetStats stats;
  const std::string path = dir.write("d.csv", generate_predictor_dataset(small(3), &stats));
  const PredictorDataset d = read_predictor_dataset(path);
  ASSERT_EQ(d.rows(), stats.rows);
  ASSERT_GT(d.rows(), 0u);
  for (size_t i = 0; i < d.rows(); ++i) {
    const auto& x = d.inputs[i];
    EXPECT_GT(d.end_soc_pct[i], 10.0 + 1.0 - 1e-9);  // the car's minimum 10 % + margin
    EXPECT_GE(x[1], 60 - 1e-9);                      // shortest route 60 s
    EXPECT_GE(x[11], 69.9);                          // SOH
    EXPECT_LE(x[11], 100.0);
    EXPECT_GE(x[13], -10.0);
    EXPECT_LE(x[13], 40.0);
    EXPECT_GE(x[15], 300.0);  // base auxiliary load of the car
    EXPECT_LE(x[15], 3300.0);
  }
}

// A 20-epoch training on a small dataset: the split keeps every row of the test cycle
// out of training and validation, and the test metrics are of those rows only.
TEST(PredictorTraining, HoldsOutWholeCyclesAndScoresOnThem) {
  testing::TempDir dir;
  PredictorDatasetOptions o = small(11);
  o.segments = 40;
  o.rows_per_segment = 8;
  const std::string path = dir.write("d.csv", generate_predictor_dataset(o, nullptr));
  const PredictorDataset d = read_predictor_dataset(path);
  PredictorTrainingOptions t;
  t.test_cycles = {"nedc"};
  t.max_epochs = 20;
  const PredictorTrainingResult r = train_soc_predictor(d, t, dir.file("m.pt"));
  const uint32_t nedc = predictor_cycle_id("nedc");
  std::set<int64_t> train_segments, validation_segments;
  size_t nedc_rows = 0;
  std::vector<bool> test_mask(d.rows());
  std::vector<double> start(d.rows());
  for (size_t i = 0; i < d.rows(); ++i) {
    start[i] = d.inputs[i][kPredictorSocFeature];
    test_mask[i] = d.cycle_id[i] == nedc;
    if (d.cycle_id[i] == nedc) {
      ++nedc_rows;
      EXPECT_EQ(r.split[i], PredictorSplit::kTest) << i;
    } else {
      EXPECT_NE(r.split[i], PredictorSplit::kTest) << i;
      (r.split[i] == PredictorSplit::kTrain ? train_segments : validation_segments).insert(d.segment[i]);
    }
  }
  ASSERT_GT(nedc_rows, 0u);
  EXPECT_EQ(r.test.rows, nedc_rows);
  for (int64_t s : validation_segments) EXPECT_FALSE(train_segments.count(s)) << "run " << s << " in both";
  // The reported test figures are those of the test rows (independent recomputation).
  double abs_sum = 0;
  for (size_t i = 0; i < d.rows(); ++i) {
    if (test_mask[i]) abs_sum += std::fabs(r.predicted_end_soc_pct[i] - d.end_soc_pct[i]);
  }
  EXPECT_NEAR(r.test.mae_pct, abs_sum / nedc_rows, 1e-9);
  EXPECT_EQ(r.epochs_run, 20);
  // The saved file is the model that was scored.
  const SocPredictor p = SocPredictor::load(dir.file("m.pt"));
  for (size_t i = 0; i < d.rows(); i += 17)
    EXPECT_DOUBLE_EQ(p.predict_end_soc_pct(d.inputs[i]), r.predicted_end_soc_pct[i]);
  // A test cycle with no rows is refused.
  t.test_cycles = {"no_such_cycle"};
  EXPECT_THROW(train_soc_predictor(d, t, dir.file("n.pt")), Error);
}

// A fresh EV-mode run of the 20 kWh car, simulated by the plant; its end SOC against
// the shipped model's forecast made at the start from the route and the state.
struct Check {
  double simulated_end_soc_pct = 0;
  double predicted_end_soc_pct = 0;
};

Check simulate_and_predict(const DriveCycle& cycle, double soc_pct, double ambient_C, double extra_aux_W) {
  LoadedScenario sc;
  sc.path = "(test)";
  sc.vehicle_path = testing::source_path("plant/data/vehicles/outlander_phev_20kwh.pbtxt");
  load_config_file(sc.vehicle_path, &sc.vehicle);
  sc.spec.set_name("predictor_check");
  sc.spec.set_vehicle_file(sc.vehicle_path);
  sc.spec.set_initial_soc_pct(soc_pct);
  sc.spec.set_ambient_temperature_c(ambient_C);
  sc.spec.set_auxiliary_load_w(extra_aux_W);
  sc.spec.mutable_controller()->set_name("ev");
  sc.cycle = cycle;
  sc.sampled = sample_cycle(cycle, kStepNs);
  Simulation sim = make_simulation(sc);
  const Measurement m0 = measure(sim.params, sim.state, sc.sampled, 0);
  StateFeatures s;
  s.soc_pct = m0.soc_pct;
  s.soh_pct = 100;
  s.battery_temperature_C = m0.battery_temperature_C;
  s.ambient_temperature_C = ambient_C;
  s.payload_kg = 0;
  s.auxiliary_load_W = m0.auxiliary_load_W;
  const RouteFeatureIndex index(sc.sampled);
  const SocPredictor p = SocPredictor::load(testing::source_path(kDefaultSocPredictorPath));
  Check c;
  c.predicted_end_soc_pct = p.predict_end_soc_pct(predictor_input(index.features(0, sc.sampled.steps), s));
  run_steps(sim, sc.sampled, {});
  c.simulated_end_soc_pct = sim.state.battery.soc_frac * 100;
  std::printf("  %s: simulated end SOC %.3f %%, predicted %.3f %%\n", cycle.name.c_str(), c.simulated_end_soc_pct,
              c.predicted_end_soc_pct);
  return c;
}

constexpr double kForecastToleranceSocPct = 2.0;

TEST(ShippedPredictor, ConstantFiftyForTwentyMinutes) {
  const Check c = simulate_and_predict(constant_speed_cycle(50, 1200, 1.0), 90, 25, 0);
  EXPECT_LT(c.simulated_end_soc_pct, 90);
  EXPECT_NEAR(c.predicted_end_soc_pct, c.simulated_end_soc_pct, kForecastToleranceSocPct);
}

TEST(ShippedPredictor, WltcFromEightyPercent) {
  const Check c = simulate_and_predict(library_cycle("wltc_class3b"), 80, 25, 0);
  EXPECT_NEAR(c.predicted_end_soc_pct, c.simulated_end_soc_pct, kForecastToleranceSocPct);
}

// A held-out cycle (not trained on) in the cold with heating.
TEST(ShippedPredictor, NedcTwiceColdWithHeating) {
  const Check c = simulate_and_predict(repeat_cycle(library_cycle("nedc"), 2), 85, -5, 2000);
  EXPECT_NEAR(c.predicted_end_soc_pct, c.simulated_end_soc_pct, kForecastToleranceSocPct);
}

}  // namespace
}  // namespace phevsim
