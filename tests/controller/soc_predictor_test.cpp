// The EV-mode SOC forecaster: route features against cycle statistics and brute force,
// and the model file's error handling. Checks against the plant are in
// tests/orchestrator/studies/predictor_dataset_test.cpp.
#include "controller/soc_predictor.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "plant/common/error.h"
#include "support/temp_dir.h"

namespace phevsim {
namespace {

constexpr uint64_t kStepNs = 100000000;  // 0.1 s, the scenarios' default
constexpr double kKmhPerMps = 3.6;
constexpr double kStandingMps = 0.1 / kKmhPerMps;

std::string shipped_model() { return testing::source_path(kDefaultSocPredictorPath); }

TEST(PredictorInput, FeaturesInDeclaredOrderWithUnits) {
  RouteFeatures r;
  r.distance_m = 1;
  r.duration_s = 2;
  r.mean_speed_mps = 3;
  r.max_speed_mps = 4;
  r.stops = 5;
  r.stop_time_s = 6;
  r.positive_kinetic_energy_m_per_s2 = 7;
  r.rms_acceleration_mps2 = 8;
  r.elevation_gain_m = 9;
  r.elevation_loss_m = 10;
  StateFeatures s;
  s.soc_pct = 11;
  s.soh_pct = 12;
  s.battery_temperature_C = 13;
  s.ambient_temperature_C = 14;
  s.payload_kg = 15;
  s.auxiliary_load_W = 16;
  const PredictorInput x = predictor_input(r, s);
  for (int i = 0; i < kPredictorFeatureCount; ++i) EXPECT_EQ(x[i], i + 1.0) << i;
  const auto& names = predictor_feature_names();
  EXPECT_STREQ(names[0], "distance_m");
  EXPECT_STREQ(names[kPredictorSocFeature], "soc_pct");
  EXPECT_STREQ(names[15], "auxiliary_load_W");
}

// A whole library cycle: the index gives cycle_stats' distance, stops, maximum speed
// and elevation (paper Table 2 definitions).
TEST(RouteFeatureIndex, WholeLibraryCycleMatchesCycleStats) {
  for (const auto& name : library_cycle_names()) {
    const DriveCycle cycle = library_cycle(name);
    const CycleStats stats = cycle_stats(cycle);
    const SampledCycle sampled = sample_cycle(cycle, kStepNs);
    const RouteFeatureIndex index(sampled);
    const RouteFeatures f = index.features(0, sampled.steps);
    EXPECT_NEAR(f.distance_m, stats.distance_m, 1e-6 * stats.distance_m) << name;
    EXPECT_EQ(f.stops, stats.stops) << name;
    EXPECT_NEAR(f.max_speed_mps * kKmhPerMps, stats.max_speed_kmh, 1e-9) << name;
    EXPECT_NEAR(f.duration_s, stats.total_time_s, 1e-9) << name;
    EXPECT_NEAR(f.mean_speed_mps * kKmhPerMps, stats.average_speed_kmh, 1e-6) << name;
    EXPECT_NEAR(f.elevation_gain_m, stats.elevation_gain_m, 1e-6 * (1 + stats.elevation_gain_m)) << name;
    EXPECT_NEAR(f.elevation_loss_m, stats.elevation_loss_m, 1e-6 * (1 + stats.elevation_loss_m)) << name;
    // Stop time: the 1 Hz table counts whole samples, the 0.1 s samples see the
    // interpolated ramp into and out of each stop: at most ~1 s per stop apart.
    EXPECT_NEAR(f.stop_time_s, stats.stop_time_s, 1.0 * (stats.stops + 1)) << name;
  }
}

// Any sub-range: against a direct loop over the samples.
TEST(RouteFeatureIndex, SubRangesMatchBruteForce) {
  const DriveCycle cycle = library_cycle("tsdc_trip42648_grade");  // has grade and stops
  const SampledCycle c = sample_cycle(cycle, kStepNs);
  const RouteFeatureIndex index(c);
  const double dt_s = 0.1;
  const uint64_t ranges[][2] = {{0, 1},         {17, 17},         {100, 1234},
                                {555, c.steps}, {0, c.steps / 2}, {c.steps - 3, c.steps}};
  for (const auto& range : ranges) {
    const uint64_t from = range[0], to = range[1];
    double distance = 0, max_speed = c.speed_mps[from], stops = 0, stop_time = 0, pke = 0, a2 = 0, gain = 0, loss = 0;
    for (uint64_t k = from; k < to; ++k) {
      const double d = c.distance_m[k + 1] - c.distance_m[k];
      distance += d;
      max_speed = std::max(max_speed, c.speed_mps[k + 1]);
      if (c.speed_mps[k] >= kStandingMps && c.speed_mps[k + 1] < kStandingMps) ++stops;
      if (c.speed_mps[k] < kStandingMps) stop_time += dt_s;
      pke += std::max(0.0, 0.5 * (c.speed_mps[k + 1] * c.speed_mps[k + 1] - c.speed_mps[k] * c.speed_mps[k]));
      const double a = (c.speed_mps[k + 1] - c.speed_mps[k]) / dt_s;
      a2 += a * a;
      const double rise = c.grade_frac[k + 1] * d;
      (rise > 0 ? gain : loss) += std::fabs(rise);
    }
    const RouteFeatures f = index.features(from, to);
    EXPECT_NEAR(f.distance_m, distance, 1e-6) << from << ".." << to;
    EXPECT_EQ(f.max_speed_mps, max_speed) << from << ".." << to;
    EXPECT_EQ(f.stops, stops) << from << ".." << to;
    EXPECT_NEAR(f.stop_time_s, stop_time, 1e-6) << from << ".." << to;
    EXPECT_NEAR(f.duration_s, (to - from) * dt_s, 1e-9);
    EXPECT_NEAR(f.positive_kinetic_energy_m_per_s2, distance > 0 ? pke / distance : 0.0, 1e-6);
    EXPECT_NEAR(f.rms_acceleration_mps2, to > from ? std::sqrt(a2 / (to - from)) : 0.0, 1e-6);
    EXPECT_NEAR(f.elevation_gain_m, gain, 1e-6);
    EXPECT_NEAR(f.elevation_loss_m, loss, 1e-6);
  }
}

// A start from rest at a m/s^2 to v, held: closed-form kinematics.
TEST(RouteFeatureIndex, ConstantSpeedRunHasClosedFormFeatures) {
  const double speed_kmh = 72, duration_s = 600, ramp_mps2 = 1.0;
  const double v = speed_kmh / kKmhPerMps, ramp_s = v / ramp_mps2;
  const SampledCycle c = sample_cycle(constant_speed_cycle(speed_kmh, duration_s, ramp_mps2), kStepNs);
  const RouteFeatures f = RouteFeatureIndex(c).features(0, c.steps);
  const double distance = 0.5 * v * ramp_s + v * (duration_s - ramp_s);
  EXPECT_NEAR(f.distance_m, distance, 1e-6);
  EXPECT_NEAR(f.max_speed_mps, v, 1e-12);
  EXPECT_EQ(f.stops, 0);
  EXPECT_NEAR(f.stop_time_s, 0.1, 1e-9);  // the first sample, at rest
  EXPECT_NEAR(f.positive_kinetic_energy_m_per_s2, 0.5 * v * v / distance, 1e-9);
  EXPECT_NEAR(f.rms_acceleration_mps2, ramp_mps2 * std::sqrt(ramp_s / duration_s), 1e-9);
  EXPECT_EQ(f.elevation_gain_m, 0);
  // Out-of-range queries are cut, never read past the end.
  const RouteFeatures g = RouteFeatureIndex(c).features(c.steps + 5, c.steps + 10);
  EXPECT_EQ(g.distance_m, 0);
  EXPECT_EQ(g.duration_s, 0);
}

TEST(SocPredictor, MissingFileIsAnInputErrorNamingIt) {
  testing::TempDir dir;
  const std::string path = dir.file("nothing_here.pt");
  try {
    SocPredictor::load(path);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInput);
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

TEST(SocPredictor, CorruptFilesAreInputErrorsNamingThem) {
  testing::TempDir dir;
  std::ifstream in(shipped_model(), std::ios::binary);
  ASSERT_TRUE(in) << shipped_model();
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_GT(bytes.size(), 1000u);
  // A truncated copy, a copy with a flipped middle, and a text file.
  std::string flipped = bytes;
  for (size_t i = bytes.size() / 3; i < bytes.size() / 3 + 64; ++i) flipped[i] = static_cast<char>(~flipped[i]);
  const std::pair<std::string, std::string> files[] = {{"truncated.pt", bytes.substr(0, bytes.size() / 2)},
                                                       {"flipped.pt", flipped},
                                                       {"text.pt", "this is not a model\n"},
                                                       {"empty.pt", ""}};
  for (const auto& [name, content] : files) {
    const std::string path = dir.file(name);
    std::ofstream(path, std::ios::binary) << content;
    try {
      SocPredictor::load(path);
      ADD_FAILURE() << name << ": loaded";
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kInput) << name;
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    }
  }
}

TEST(SocPredictor, ShippedModelLoadsWithItsShape) {
  const SocPredictor p = SocPredictor::load(shipped_model());
  const std::vector<int> w = p.layer_widths();
  ASSERT_GE(w.size(), 3u);
  EXPECT_EQ(w.front(), kPredictorFeatureCount);
  EXPECT_EQ(w.back(), 1);
}

// Physical sense of the shipped model (20 kWh car, 25 °C, new pack, 90 % SOC): driving
// further at a steady speed uses more charge, and an empty route uses almost none.
TEST(SocPredictor, ShippedModelUsesMoreChargeOnLongerRoutes) {
  const SocPredictor p = SocPredictor::load(shipped_model());
  StateFeatures s;
  s.soc_pct = 90;
  s.auxiliary_load_W = 300;
  const SampledCycle c = sample_cycle(constant_speed_cycle(60, 3600, 1.0), kStepNs);
  const RouteFeatureIndex index(c);
  double previous = p.predict_end_soc_pct(predictor_input(index.features(0, 600), s));
  EXPECT_NEAR(previous, 90, 1.5);  // 1 minute, ~0.6 km
  for (uint64_t to = 6000; to <= c.steps; to += 6000) {
    const double now = p.predict_end_soc_pct(predictor_input(index.features(0, to), s));
    EXPECT_LT(now, previous) << to;
    previous = now;
  }
}

}  // namespace
}  // namespace phevsim
