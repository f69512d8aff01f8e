// Synthetic real-world-like drive cycles (`phevsim cycle synth`, issue 6): micro-trips
// cut from recorded cycles, chained by a Markov chain over micro-trip classes, selected
// and scaled until a set of paper-Table-2 statistics is met, plus a random altitude
// profile of a chosen hilliness. Pure functions: no I/O, no global state, the random
// generator is seeded from the caller's seed. Method and choices: docs/cycles.md,
// section "Synthetic real-world-like cycles".
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "plant/cycles/drive_cycle.h"

namespace phevsim {

// Library cycles the generator draws micro-trips from by default: recorded (or
// real-world-derived) driving. WLTC (itself assembled and smoothed from in-use data)
// and NEDC (modal: constant accelerations and cruises) are left out as synthetic.
const std::vector<std::string>& default_synth_source_cycles();

// Markov states: micro-trips classed by their mean driving speed (distance / moving time).
enum class MicroTripClass { kCongested = 0, kUrban = 1, kSuburban = 2, kFast = 3 };
constexpr int kMicroTripClassCount = 4;
// Upper bounds (exclusive) of the mean driving speed of the first three classes, km/h.
constexpr double kCongestedBelowKmh = 15.0;
constexpr double kUrbanBelowKmh = 35.0;
constexpr double kSuburbanBelowKmh = 60.0;
MicroTripClass classify_micro_trip(double mean_driving_speed_kmh);
const char* micro_trip_class_name(MicroTripClass c);

// One micro-trip of a source cycle, at 1 Hz: a stop period (standing samples), then a
// driving period (moving samples, all >= 0.1 km/h) until the next standing sample.
struct MicroTrip {
  std::string source;                     // name of the source cycle
  int index = 0;                          // 0-based position among its source's micro-trips
  int stop_samples = 0;                   // standing samples before the driving period (0 if the source starts moving)
  int following_stop_samples = 0;         // standing samples after it (the stop that ends it), >= 1
  std::vector<double> driving_speed_mps;  // the moving samples, 1 s apart
  double distance_m = 0;                  // trapezoidal, from the last standing sample to the next one
  double mean_driving_speed_kmh = 0;      // distance / moving samples
  double max_speed_kmh = 0;
  MicroTripClass micro_trip_class = MicroTripClass::kUrban;
};

// Splits `cycle` (resampled at 1 s first, so any spacing works) at its stops: one
// micro-trip per moving run that ends in a standing sample, so the count equals
// cycle_stats(cycle).stops for a 1 Hz cycle. A moving run at the very end (a cycle
// that does not end at rest) is dropped. Throws Error(kInput) for a cycle shorter than 1 s.
std::vector<MicroTrip> extract_micro_trips(const DriveCycle& cycle);

// The largest speed change per second of a cycle resampled at 1 s, both signs (m/s^2):
// the physical-plausibility bound a synthesized cycle must stay within.
struct AccelerationRange {
  double max_acceleration_mps2 = 0;  // >= 0
  double max_deceleration_mps2 = 0;  // >= 0, magnitude of the steepest fall
};
AccelerationRange acceleration_range(const DriveCycle& cycle);

// Markov chain over micro-trip classes. transition[i][j] = P(next class j | class i),
// estimated from consecutive micro-trips within each source cycle (a source's last
// micro-trip has no successor), with kTransitionPseudoCount added to every cell so that
// classes seen rarely stay reachable; rows sum to 1. initial[j] = class frequencies
// (with the same pseudo-count). trips[j] = number of micro-trips of class j.
struct MicroTripMarkovChain {
  std::array<double, kMicroTripClassCount> initial{};
  std::array<std::array<double, kMicroTripClassCount>, kMicroTripClassCount> transition{};
  std::array<int, kMicroTripClassCount> trips{};
};
constexpr double kTransitionPseudoCount = 0.5;
// `trips_by_source`: the micro-trips of each source cycle in their order.
MicroTripMarkovChain estimate_markov_chain(const std::vector<std::vector<MicroTrip>>& trips_by_source);

// What a synthesized cycle must meet (definitions of cycle_stats). Times are whole
// seconds because the cycle is a 1 Hz table: it has total_time_s + 1 samples,
// stop_time_s of them standing, so the driving time is total - stop + 1 s.
struct SynthTargets {
  double total_time_s = 0;
  double stop_time_s = 0;
  int stops = 0;
  double distance_m = 0;
  double max_speed_kmh = 0;
  // Optional consistency checks: distance / total time, distance / driving time. Both are
  // fixed by the three targets above; a value that disagrees by more than
  // kSynthTolerance makes the targets impossible.
  std::optional<double> average_speed_kmh;
  std::optional<double> average_driving_speed_kmh;
  // RMS road grade over distance, %; 0 = flat road.
  double hilliness_rms_grade_pct = 0;
};
// Relative tolerance of every target but the number of stops (which is met exactly).
constexpr double kSynthTolerance = 0.05;
// Steepest hilliness accepted, % RMS grade: the random profile peaks at ~2.5x its RMS,
// so 10 % keeps every grade well inside the loader's ±50 %.
constexpr double kMaxHillinessRmsGradePct = 10.0;

// Throws Error(kConfig) naming the target and the allowed values when the targets are
// not finite, out of range or contradict each other (e.g. average speed vs distance /
// time, a max speed below the average driving speed, fewer than one standing second per
// stop period).
void validate_synth_targets(const SynthTargets& targets);

struct SynthResult {
  DriveCycle cycle;                // 1 Hz, starts and ends at rest, grade_frac from the altitude profile
  std::vector<double> altitude_m;  // altitude of each sample relative to the start
  CycleStats achieved;             // cycle_stats(cycle)
  double rms_grade_pct = 0;        // achieved RMS grade over distance
  double speed_scale = 1;          // factor on the source speeds of all driving periods but the fastest
  double peak_speed_scale = 1;     // factor on the driving period holding the max speed (= speed_scale
                                   // when the cycle has one driving period)
  double time_scale = 1;           // driving samples after / before resampling in time
  int source_micro_trips = 0;      // source micro-trips chained (>= stops; the rest joined rolling)
  std::array<int, kMicroTripClassCount> class_counts{};  // of those, per class
  AccelerationRange sources_acceleration;                // bound the cycle stays within
};

// Builds a cycle meeting `targets` from the micro-trips of `sources` (precondition:
// recorded cycles starting and ending at rest; the default set is
// default_synth_source_cycles()), using a std::mt19937_64 seeded from `seed` (same seed
// and inputs -> identical cycle). Throws Error(kConfig) when the targets are invalid
// (validate_synth_targets) or no candidate meets them within kSynthTolerance (the
// message gives the best attempt), Error(kInput) when the sources have no micro-trips.
SynthResult synthesize_cycle(const std::vector<DriveCycle>& sources, const SynthTargets& targets, uint64_t seed,
                             const std::string& name);

// The cycle as CSV in the library format: `time_s,speed_kmh,speed_mps,grade_frac,
// rel_altitude_m` (load_cycle_csv reads grade_frac; rel_altitude_m is the same profile),
// after `comment_lines` each written as "# line".
std::string synth_cycle_csv(const SynthResult& result, const std::vector<std::string>& comment_lines);

}  // namespace phevsim
