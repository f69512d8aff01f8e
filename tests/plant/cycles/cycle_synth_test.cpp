// `phevsim cycle synth` (plant/cycles/cycle_synth.h): micro-trip extraction, the Markov
// chain, synthesized cycles against their targets and physical plausibility, determinism,
// impossible targets, and the six shipped tehran_N cycles against paper Table 2.
#include "plant/cycles/cycle_synth.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <numeric>
#include <sstream>
#include <string>
#include <vector>

#include "plant/common/error.h"
#include "plant/common/units.h"
#include "plant/cycles/drive_cycle.h"

namespace phevsim {
namespace {

using ::testing::HasSubstr;

constexpr double kStandingKmh = 0.1;

std::vector<DriveCycle> sources() {
  std::vector<DriveCycle> out;
  for (const auto& name : default_synth_source_cycles()) out.push_back(library_cycle(name));
  return out;
}

// Largest rise and fall of speed per second over all sources, m/s^2 (computed here from
// the traces, independently of the code under test).
AccelerationRange sources_range() {
  AccelerationRange r;
  for (const auto& c : sources()) {
    for (size_t i = 1; i < c.speed_mps.size(); ++i) {
      const double a = (c.speed_mps[i] - c.speed_mps[i - 1]) / (c.time_s[i] - c.time_s[i - 1]);
      r.max_acceleration_mps2 = std::max(r.max_acceleration_mps2, a);
      r.max_deceleration_mps2 = std::max(r.max_deceleration_mps2, -a);
    }
  }
  return r;
}

bool within(double achieved, double target, double tolerance) {
  return std::fabs(achieved - target) <= tolerance * std::fabs(target);
}

// Every target within 5 % (stops exactly) and the cycle physically plausible.
void expect_meets(const SynthResult& r, const SynthTargets& t) {
  const CycleStats s = cycle_stats(r.cycle);
  // The reported statistics are cycle_stats' own.
  EXPECT_EQ(s.distance_m, r.achieved.distance_m);
  EXPECT_EQ(s.stops, r.achieved.stops);
  EXPECT_EQ(s.stops, t.stops);
  EXPECT_TRUE(within(s.total_time_s, t.total_time_s, kSynthTolerance)) << s.total_time_s;
  EXPECT_TRUE(within(s.stop_time_s, t.stop_time_s, kSynthTolerance)) << s.stop_time_s;
  EXPECT_TRUE(within(s.distance_m, t.distance_m, kSynthTolerance)) << s.distance_m;
  EXPECT_TRUE(within(s.max_speed_kmh, t.max_speed_kmh, kSynthTolerance)) << s.max_speed_kmh;
  if (t.average_speed_kmh) EXPECT_TRUE(within(s.average_speed_kmh, *t.average_speed_kmh, kSynthTolerance));
  if (t.average_driving_speed_kmh) {
    EXPECT_TRUE(within(s.average_driving_speed_kmh, *t.average_driving_speed_kmh, kSynthTolerance));
  }
  // Starts and ends at rest, 1 Hz.
  const auto& v = r.cycle.speed_mps;
  ASSERT_GE(v.size(), 3u);
  EXPECT_LT(v.front() * units::kKmhPerMps, kStandingKmh);
  EXPECT_LT(v.back() * units::kKmhPerMps, kStandingKmh);
  for (size_t i = 0; i < r.cycle.time_s.size(); ++i) ASSERT_EQ(r.cycle.time_s[i], static_cast<double>(i));
  // No speed step beyond the sources' steepest.
  const AccelerationRange bound = sources_range();
  for (size_t i = 1; i < v.size(); ++i) {
    ASSERT_LE(v[i] - v[i - 1], bound.max_acceleration_mps2) << "at " << i;
    ASSERT_LE(v[i - 1] - v[i], bound.max_deceleration_mps2) << "at " << i;
  }
  // Hilliness as asked.
  if (t.hilliness_rms_grade_pct > 0) {
    EXPECT_TRUE(within(r.rms_grade_pct, t.hilliness_rms_grade_pct, kSynthTolerance)) << r.rms_grade_pct;
    EXPECT_GT(s.elevation_gain_m, 0.0);
  } else {
    for (double g : r.cycle.grade_frac) ASSERT_EQ(g, 0.0);
  }
}

SynthTargets targets(double total_s, double stop_s, int stops, double distance_km, double max_kmh) {
  SynthTargets t;
  t.total_time_s = total_s;
  t.stop_time_s = stop_s;
  t.stops = stops;
  t.distance_m = distance_km * units::kMetresPerKm;
  t.max_speed_kmh = max_kmh;
  return t;
}

// Paper Table 2 (paper/000_477e51b15d5a4772.txt, section 3) under the reading of
// docs/cycles.md: "Average speed" is distance / driving time in km/h, and the "Total
// distance" row is average speed (km/h) x driving time (s), i.e. 3.6 x metres.
struct TehranRoute {
  const char* name;
  double table_distance_row;  // as printed ("m")
  double total_time_s;
  double driving_time_s;  // as printed; phevsim's 1 Hz definition gives 1 s more
  double stop_time_s;
  double average_speed_kmh;  // as printed: the average driving speed
  double max_speed_kmh;
  int stops;
  uint64_t seed;  // as in plant/data/cycles/make_tehran_cycles.sh
};
constexpr TehranRoute kTehran[] = {
    {"tehran_1", 66714.34, 1822, 1735, 87, 38.45, 86.39, 2, 1},
    {"tehran_2", 17895.76, 2588, 2270, 318, 7.88, 72.67, 25, 2},
    {"tehran_3", 34096.90, 1975, 1834, 141, 18.59, 53.23, 4, 3},
    {"tehran_4", 128731.56, 4485, 2887, 1598, 44.59, 94.15, 3, 4},
    {"tehran_5", 40936.84, 969, 931, 38, 43.97, 98.30, 1, 5},
    {"tehran_6", 46571.59, 1468, 1368, 100, 34.04, 79.81, 3, 6},
};
constexpr double kTableDistanceUnitsPerMetre = 3.6;  // the row is km/h x s
constexpr double kTehranHillinessPct = 2.5;          // make_tehran_cycles.sh

SynthTargets tehran_targets(const TehranRoute& r) {
  // The script passes the distance rounded to 10 m / 1000 = 5 decimals of km.
  SynthTargets t =
      targets(r.total_time_s, r.stop_time_s, r.stops,
              std::round(r.table_distance_row / kTableDistanceUnitsPerMetre * 100.0) / 100000.0, r.max_speed_kmh);
  t.average_driving_speed_kmh = r.average_speed_kmh;
  t.hilliness_rms_grade_pct = kTehranHillinessPct;
  return t;
}

// --- micro-trips --------------------------------------------------------------------

TEST(MicroTrips, SplitsAHandMadeCycleAtItsStops) {
  DriveCycle c;
  c.name = "hand";
  const std::vector<double> kmh = {0, 0, 5, 10, 5, 0, 0, 0, 3, 0, 0};
  for (size_t i = 0; i < kmh.size(); ++i) {
    c.time_s.push_back(static_cast<double>(i));
    c.speed_mps.push_back(kmh[i] / units::kKmhPerMps);
  }
  c.grade_frac.assign(kmh.size(), 0.0);
  const auto trips = extract_micro_trips(c);
  ASSERT_EQ(trips.size(), 2u);
  EXPECT_EQ(static_cast<int>(trips.size()), cycle_stats(c).stops);
  EXPECT_EQ(trips[0].stop_samples, 2);
  EXPECT_EQ(trips[0].driving_speed_mps.size(), 3u);
  EXPECT_EQ(trips[0].following_stop_samples, 3);
  EXPECT_NEAR(trips[0].distance_m, 20.0 / units::kKmhPerMps, 1e-12);
  EXPECT_NEAR(trips[0].max_speed_kmh, 10.0, 1e-12);
  EXPECT_EQ(trips[0].micro_trip_class, MicroTripClass::kCongested);
  EXPECT_EQ(trips[1].stop_samples, 3);
  EXPECT_EQ(trips[1].driving_speed_mps.size(), 1u);
  EXPECT_EQ(trips[1].following_stop_samples, 2);
  EXPECT_EQ(trips[1].index, 1);
}

TEST(MicroTrips, CountEqualsTheStopsOfEveryLibraryCycle) {
  for (const auto& name : library_cycle_names()) {
    SCOPED_TRACE(name);
    const DriveCycle c = library_cycle(name);
    const CycleStats s = cycle_stats(c);
    const auto trips = extract_micro_trips(c);
    EXPECT_EQ(static_cast<int>(trips.size()), s.stops);
    // Stop periods + driving periods + the final stop cover every sample of a 1 Hz cycle.
    int samples = trips.empty() ? 0 : trips.back().following_stop_samples;
    double distance_m = 0;
    for (const auto& t : trips) {
      samples += t.stop_samples + static_cast<int>(t.driving_speed_mps.size());
      distance_m += t.distance_m;
      for (double v : t.driving_speed_mps) ASSERT_GE(v * units::kKmhPerMps, kStandingKmh);
      EXPECT_EQ(t.micro_trip_class, classify_micro_trip(t.mean_driving_speed_kmh));
    }
    EXPECT_EQ(samples, static_cast<int>(c.time_s.size()));
    EXPECT_NEAR(distance_m, s.distance_m, 1e-6 * s.distance_m);
  }
}

TEST(MicroTrips, UddsFirstMicroTrip) {
  // UDDS stands for its first 21 samples (0 ... 20 s), then drives 104 s to its first
  // stop; 17 micro-trips for its 17 stops (EPA).
  const auto trips = extract_micro_trips(library_cycle("udds"));
  ASSERT_EQ(trips.size(), 17u);
  EXPECT_EQ(trips[0].stop_samples, 21);
  EXPECT_EQ(trips[0].driving_speed_mps.size(), 104u);
}

TEST(MarkovChain, RowsAreProbabilitiesAndCountsCoverThePool) {
  std::vector<std::vector<MicroTrip>> by_source;
  int total = 0;
  for (const auto& c : sources()) {
    by_source.push_back(extract_micro_trips(c));
    total += static_cast<int>(by_source.back().size());
  }
  const MicroTripMarkovChain chain = estimate_markov_chain(by_source);
  EXPECT_EQ(std::accumulate(chain.trips.begin(), chain.trips.end(), 0), total);
  EXPECT_NEAR(std::accumulate(chain.initial.begin(), chain.initial.end(), 0.0), 1.0, 1e-12);
  for (const auto& row : chain.transition) {
    EXPECT_NEAR(std::accumulate(row.begin(), row.end(), 0.0), 1.0, 1e-12);
    for (double p : row) EXPECT_GT(p, 0.0);  // pseudo-count: every class reachable
  }
  // All four classes occur in the recorded sources.
  for (int n : chain.trips) EXPECT_GT(n, 0);
}

// --- synthesis ----------------------------------------------------------------------

TEST(CycleSynth, MeetsEachTehranTargetOfTable2) {
  const auto src = sources();
  for (const auto& route : kTehran) {
    SCOPED_TRACE(route.name);
    const SynthTargets t = tehran_targets(route);
    const SynthResult r = synthesize_cycle(src, t, route.seed, route.name);
    expect_meets(r, t);
  }
}

TEST(CycleSynth, MeetsOtherTargetSets) {
  const auto src = sources();
  struct Case {
    SynthTargets t;
    uint64_t seed;
  };
  std::vector<Case> cases;
  // UDDS-like, Artemis-urban-like, a motorway run, a short flat urban one.
  cases.push_back({targets(1369, 259, 17, 11.99, 91.2), 7});
  cases.back().t.average_speed_kmh = 31.53;
  cases.push_back({targets(993, 283, 22, 4.87, 57.7), 8});
  cases.push_back({targets(1200, 30, 2, 26.6667, 130.0), 9});
  cases.back().t.average_speed_kmh = 80.0;
  cases.back().t.hilliness_rms_grade_pct = 1.0;
  cases.push_back({targets(600, 60, 5, 4.1667, 60.0), 10});
  cases.back().t.hilliness_rms_grade_pct = 0.0;
  for (const auto& c : cases) {
    SCOPED_TRACE(c.t.total_time_s);
    expect_meets(synthesize_cycle(src, c.t, c.seed, "case"), c.t);
  }
}

TEST(CycleSynth, SameSeedSameCycleOtherSeedOtherCycle) {
  const auto src = sources();
  const SynthTargets t = tehran_targets(kTehran[2]);
  const SynthResult a = synthesize_cycle(src, t, 42, "a");
  const SynthResult b = synthesize_cycle(src, t, 42, "a");
  const SynthResult c = synthesize_cycle(src, t, 43, "a");
  EXPECT_EQ(a.cycle.speed_mps, b.cycle.speed_mps);
  EXPECT_EQ(a.cycle.grade_frac, b.cycle.grade_frac);
  EXPECT_NE(a.cycle.speed_mps, c.cycle.speed_mps);
  EXPECT_NE(a.cycle.grade_frac, c.cycle.grade_frac);
  expect_meets(c, t);
}

TEST(CycleSynth, HillinessDoesNotChangeTheSpeedTrace) {
  const auto src = sources();
  SynthTargets t = tehran_targets(kTehran[4]);
  const SynthResult hilly = synthesize_cycle(src, t, 5, "x");
  t.hilliness_rms_grade_pct = 0.0;
  const SynthResult flat = synthesize_cycle(src, t, 5, "x");
  EXPECT_EQ(hilly.cycle.speed_mps, flat.cycle.speed_mps);
}

TEST(CycleSynth, CsvReadsBackToTheSameCycle) {
  const SynthResult r = synthesize_cycle(sources(), tehran_targets(kTehran[0]), 1, "roundtrip");
  const std::string path = ::testing::TempDir() + "/roundtrip.csv";
  {
    std::ofstream out(path);
    out << synth_cycle_csv(r, {"a comment"});
  }
  const DriveCycle back = load_cycle_csv(path);
  EXPECT_EQ(back.time_s, r.cycle.time_s);
  EXPECT_EQ(back.speed_mps, r.cycle.speed_mps);
  EXPECT_EQ(back.grade_frac, r.cycle.grade_frac);
  std::filesystem::remove(path);
}

std::string config_error_of(const SynthTargets& t) {
  try {
    synthesize_cycle(sources(), t, 1, "x");
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kConfig);
    EXPECT_EQ(e.exit_status(), 2);
    return e.what();
  }
  return "";
}

TEST(CycleSynth, ImpossibleTargetsAreConfigErrors) {
  const SynthTargets ok = tehran_targets(kTehran[0]);
  SynthTargets t = ok;
  // Table 2 read literally: 66.7 km in 1822 s is 132 km/h on average, above the max.
  t.distance_m = kTehran[0].table_distance_row;
  EXPECT_THAT(config_error_of(t), HasSubstr("average driving speed 38.45 km/h contradicts"));
  t = ok;
  t.average_driving_speed_kmh.reset();
  t.average_speed_kmh = 38.45;  // the driving average given as the total-time average
  EXPECT_THAT(config_error_of(t), HasSubstr("average speed 38.45 km/h contradicts"));
  t = ok;
  t.max_speed_kmh = 30.0;  // below the average driving speed
  EXPECT_THAT(config_error_of(t), HasSubstr("max speed"));
  t = ok;
  t.stop_time_s = 2;  // 2 stops need 3 standing seconds at least
  EXPECT_THAT(config_error_of(t), HasSubstr("stops + 1"));
  t = ok;
  t.total_time_s = 1822.5;
  EXPECT_THAT(config_error_of(t), HasSubstr("whole number of seconds"));
  t = ok;
  t.stops = 0;
  EXPECT_THAT(config_error_of(t), HasSubstr("stops 0"));
  t = ok;
  t.hilliness_rms_grade_pct = 20.0;
  EXPECT_THAT(config_error_of(t), HasSubstr("hilliness"));
  t = ok;
  t.distance_m = -1.0;
  EXPECT_THAT(config_error_of(t), HasSubstr("distance"));
  // Consistent but out of reach of the sources: 300 km/h.
  t = targets(600, 60, 5, 4.1667, 300.0);
  EXPECT_THAT(config_error_of(t), HasSubstr("no sequence of the sources' micro-trips meets the targets"));
}

// --- the shipped cycles -------------------------------------------------------------

TEST(TehranCycles, ShippedFilesMeetTable2UnderTheChosenReading) {
  for (const auto& route : kTehran) {
    SCOPED_TRACE(route.name);
    const CycleStats s = cycle_stats(library_cycle(route.name));
    const double distance_m = route.table_distance_row / kTableDistanceUnitsPerMetre;
    EXPECT_EQ(s.stops, route.stops);
    EXPECT_TRUE(within(s.total_time_s, route.total_time_s, kSynthTolerance)) << s.total_time_s;
    EXPECT_TRUE(within(s.stop_time_s, route.stop_time_s, kSynthTolerance)) << s.stop_time_s;
    EXPECT_TRUE(within(s.driving_time_s, route.driving_time_s, kSynthTolerance)) << s.driving_time_s;
    EXPECT_TRUE(within(s.distance_m, distance_m, kSynthTolerance)) << s.distance_m;
    EXPECT_TRUE(within(s.average_driving_speed_kmh, route.average_speed_kmh, kSynthTolerance))
        << s.average_driving_speed_kmh;
    EXPECT_TRUE(within(s.max_speed_kmh, route.max_speed_kmh, kSynthTolerance)) << s.max_speed_kmh;
    EXPECT_GT(s.elevation_gain_m, 0.0);  // they carry grade
  }
}

TEST(TehranCycles, ShippedFilesAreWhatTheirRecipeMakes) {
  // make_tehran_cycles.sh run with this build must give the very same files: if this
  // fails after a change of the generator, rerun the script and commit the new cycles.
  const auto src = sources();
  for (const auto& route : kTehran) {
    SCOPED_TRACE(route.name);
    const DriveCycle shipped = library_cycle(route.name);
    const SynthResult r = synthesize_cycle(src, tehran_targets(route), route.seed, route.name);
    EXPECT_EQ(shipped.speed_mps, r.cycle.speed_mps);
    EXPECT_EQ(shipped.grade_frac, r.cycle.grade_frac);
  }
}

}  // namespace
}  // namespace phevsim
