#include "plant/cycles/cycle_synth.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <numeric>
#include <random>

#include "plant/common/error.h"
#include "plant/common/units.h"

namespace phevsim {
namespace {

constexpr double kSamplePeriod_s = 1.0;  // synthesized cycles are 1 Hz tables

// --- search -------------------------------------------------------------------------
// Random Markov walks tried, then single-change refinements of the best one. Each
// evaluation assembles one cycle (a few thousand samples), so this is well under a
// second for the Tehran targets.
constexpr int kWalkCandidates = 3000;
constexpr int kRefinementSteps = 3000;
// The walk's transition probabilities are tilted towards classes by weights
// exp(u), u uniform in ±kMaxLogTilt per class and walk: the estimated chain alone
// reproduces the sources' mix of driving, a tilt lets the walk reach e.g. the far more
// congested mix of Tehran 2 while the order of classes still follows the chain.
constexpr double kMaxLogTilt = 4.0;
// Speed scales allowed (distance, and max speed when the cycle has two or more driving
// periods), ±25 %: the congested Artemis micro-trips creep at ~9 km/h, Tehran 2 at
// ~7 km/h. Accelerations stay within the sources' extremes whatever the scale (checked).
constexpr double kMaxSpeedScaleDeviation = 0.25;
// Uniform stretch/compression of the driving periods in time, to hit the driving time
// exactly: ±10 % (accelerations change by the inverse factor, checked below).
constexpr double kMaxTimeScaleDeviation = 0.10;
// Cost = relative max-speed error + this weight x (|ln speed scales| + |ln time scale|):
// among candidates meeting the max speed, prefer the least distorted one.
constexpr double kDistortionCostWeight = 0.2;
// Rounding of the stored speed (1e-4 km/h) and grade (1e-7) moves a speed step by at most
// ~3e-5 m/s^2: candidates keep this margin below the sources' extreme accelerations.
constexpr double kAccelerationMargin_mps2 = 1e-4;
// As steps per unit (exact powers of ten): round(x * steps) / steps is the double nearest
// the printed decimal, so the written CSV reads back bit-identical.
constexpr double kSpeedStepsPerKmh = 1e4;
constexpr double kGradeStepsPerFrac = 1e7;

// Two source driving periods joined without a stop meet at this fraction of the lower
// of their mean driving speeds (a quarter: low enough to keep most of the creeping of
// congested micro-trips, whose removal at one half made Tehran 2's 7.9 km/h unreachable): the first is cut after it
// last falls to that speed, the second from where it first reaches it. In traffic this is a slow-down that does not
// come to a halt; the speed step at the joint is no larger than a step of either source.
constexpr double kRollingJoinFraction = 0.25;

// --- altitude profile ---------------------------------------------------------------
// A sum of sinusoidal grade components over distance with random wavelengths (log-uniform
// between a short rise and a long hillside), amplitudes and phases, scaled to the RMS
// grade asked for. Separate random stream so that the speed trace does not depend on the
// hilliness.
constexpr int kHillComponents = 6;
constexpr double kShortestHillWavelength_m = 250.0;
constexpr double kLongestHillWavelength_m = 4000.0;
constexpr double kMinHillAmplitude = 0.5;  // relative, before scaling to the RMS grade
constexpr double kMaxHillAmplitude = 1.0;
constexpr uint64_t kTraceStream = 1;
constexpr uint64_t kAltitudeStream = 2;

// Random draws. <random>'s distributions are implementation-defined (libstdc++ and
// libc++ differ); these are not, so one seed gives one cycle with any standard library
// (std::mt19937_64 and std::seed_seq are fully specified).
constexpr double kTwoToMinus53 = 1.0 / 9007199254740992.0;
double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * kTwoToMinus53; }
double uniform_real(std::mt19937_64& rng, double low, double high) { return low + (high - low) * uniform01(rng); }
// 0 ... n-1. Precondition: n >= 1.
size_t uniform_index(std::mt19937_64& rng, size_t n) {
  return std::min(n - 1, static_cast<size_t>(uniform01(rng) * static_cast<double>(n)));
}
// Index drawn with probability proportional to `weights` (>= 0, at least one > 0).
template <size_t N>
int pick_weighted(std::mt19937_64& rng, const std::array<double, N>& weights) {
  const double total = std::accumulate(weights.begin(), weights.end(), 0.0);
  double u = uniform01(rng) * total;
  int last_positive = 0;
  for (size_t j = 0; j < N; ++j) {
    if (weights[j] <= 0.0) continue;
    last_positive = static_cast<int>(j);
    if (u < weights[j]) return last_positive;
    u -= weights[j];
  }
  return last_positive;
}
void shuffle_in_place(std::mt19937_64& rng, std::vector<int>* items) {
  for (size_t i = items->size(); i > 1; --i) std::swap((*items)[i - 1], (*items)[uniform_index(rng, i)]);
}

std::string number(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6g", value);
  return buffer;
}

double kmh(double mps) { return mps * units::kKmhPerMps; }

double round_to(double value, double steps_per_unit) { return std::round(value * steps_per_unit) / steps_per_unit; }

// Whole-number check for times given in seconds.
bool is_whole(double value) { return std::isfinite(value) && value == std::floor(value); }

// Largest-remainder split of `total` units into parts proportional to `weights`, each
// part at least `minimum`. Precondition: total >= minimum * weights.size(), weights >= 0.
std::vector<int> split_proportionally(int total, const std::vector<double>& weights, int minimum) {
  const int parts = static_cast<int>(weights.size());
  std::vector<int> out(parts, minimum);
  const int rest = total - minimum * parts;
  const double weight_sum = std::accumulate(weights.begin(), weights.end(), 0.0);
  std::vector<std::pair<double, int>> remainders;
  int given = 0;
  for (int p = 0; p < parts; ++p) {
    const double share = weight_sum > 0 ? rest * weights[p] / weight_sum : static_cast<double>(rest) / parts;
    const int whole = static_cast<int>(std::floor(share));
    out[p] += whole;
    given += whole;
    remainders.emplace_back(share - whole, p);
  }
  // Ties broken by position, so the split is deterministic.
  std::stable_sort(remainders.begin(), remainders.end(),
                   [](const auto& a, const auto& b) { return a.first > b.first; });
  for (int k = 0; k < rest - given; ++k) ++out[remainders[k % parts].second];
  return out;
}

// `run` (samples 1 s apart) resampled to `length` samples by linear interpolation with
// the first and last samples kept: every new sample lies between two old ones, so no
// sample falls below the run's minimum (still moving) and no step is steeper than the
// old slope times the compression factor.
std::vector<double> resample_run(const std::vector<double>& run, int length) {
  const int old_length = static_cast<int>(run.size());
  if (length == old_length) return run;
  if (length == 1) return {*std::max_element(run.begin(), run.end())};
  if (old_length == 1) return std::vector<double>(length, run.front());
  std::vector<double> out(length);
  const double step = static_cast<double>(old_length - 1) / (length - 1);
  for (int j = 0; j < length; ++j) {
    const double x = j * step;
    const int i = std::min(static_cast<int>(std::floor(x)), old_length - 2);
    const double w = x - i;
    out[j] = run[i] + w * (run[i + 1] - run[i]);
  }
  out.back() = run.back();
  return out;
}

// A candidate: source micro-trips in order (indices into the pool) and, after each,
// whether the synthesized cycle stops there (the last one always does).
struct Candidate {
  std::vector<int> trips;
  std::vector<bool> stop_after;
};

// A candidate turned into a speed trace, with how well it meets the targets.
struct Evaluation {
  bool feasible = false;
  double cost = std::numeric_limits<double>::infinity();
  std::string why_infeasible;     // what failed, with figures
  std::string failure_kind;       // the same without figures, to count the commonest
  std::vector<double> speed_mps;  // total_time_s + 1 samples
  double speed_scale = 1;         // all driving periods but the one with the top speed
  double peak_speed_scale = 1;    // the driving period with the top speed
  double time_scale = 1;
  double max_speed_kmh = 0;
};

class Synthesizer {
 public:
  Synthesizer(const std::vector<MicroTrip>& pool, const MicroTripMarkovChain& chain, const SynthTargets& targets,
              const AccelerationRange& bound)
      : pool_(pool), chain_(chain), targets_(targets), bound_(bound) {
    for (size_t i = 0; i < pool_.size(); ++i) by_class_[static_cast<int>(pool_[i].micro_trip_class)].push_back(i);
    total_samples_ = static_cast<int>(targets_.total_time_s) + 1;
    stop_samples_ = static_cast<int>(targets_.stop_time_s);
    driving_samples_ = total_samples_ - stop_samples_;
  }

  // Next class after `from` (-1: the first) under the chain tilted by `tilt`.
  int draw_class(std::mt19937_64& rng, int from, const std::array<double, kMicroTripClassCount>& tilt) const {
    std::array<double, kMicroTripClassCount> w{};
    for (int j = 0; j < kMicroTripClassCount; ++j) {
      const double p = from < 0 ? chain_.initial[j] : chain_.transition[from][j];
      w[j] = by_class_[j].empty() ? 0.0 : p * tilt[j];
    }
    return pick_weighted(rng, w);
  }

  int draw_trip_of_class(std::mt19937_64& rng, int c) const {
    return static_cast<int>(by_class_[c][uniform_index(rng, by_class_[c].size())]);
  }

  // A Markov walk until the driving time is covered and there are enough micro-trips for
  // the stops; then `stops` of its joints (the last one included) chosen to be stops.
  Candidate walk(std::mt19937_64& rng, const std::array<double, kMicroTripClassCount>& tilt) const {
    Candidate c;
    int covered = 0;
    int state = -1;
    while (covered < driving_samples_ || static_cast<int>(c.trips.size()) < targets_.stops) {
      state = draw_class(rng, state, tilt);
      const int trip = draw_trip_of_class(rng, state);
      c.trips.push_back(trip);
      covered += static_cast<int>(pool_[trip].driving_speed_mps.size());
    }
    const int joints = static_cast<int>(c.trips.size()) - 1;
    std::vector<int> order(joints);
    std::iota(order.begin(), order.end(), 0);
    shuffle_in_place(rng, &order);
    c.stop_after.assign(c.trips.size(), false);
    c.stop_after.back() = true;
    for (int k = 0; k + 1 < targets_.stops; ++k) c.stop_after[order[k]] = true;
    return c;
  }

  // One random change of `c`: another micro-trip of the same class (keeps the class
  // sequence), a stop moved to another joint, a micro-trip removed, or one inserted
  // with its class drawn from the chain given its predecessor. False if not applicable.
  bool mutate(std::mt19937_64& rng, Candidate* c) const {
    constexpr size_t kMutationKinds = 4;
    const int size = static_cast<int>(c->trips.size());
    const auto position = [&](std::mt19937_64& r) { return static_cast<int>(uniform_index(r, size)); };
    switch (uniform_index(rng, kMutationKinds)) {
      case 0: {
        const int k = position(rng);
        c->trips[k] = draw_trip_of_class(rng, static_cast<int>(pool_[c->trips[k]].micro_trip_class));
        return true;
      }
      case 1: {
        std::vector<int> stops, rolls;
        for (int k = 0; k + 1 < size; ++k) (c->stop_after[k] ? stops : rolls).push_back(k);
        if (stops.empty() || rolls.empty()) return false;
        c->stop_after[stops[uniform_index(rng, stops.size())]] = false;
        c->stop_after[rolls[uniform_index(rng, rolls.size())]] = true;
        return true;
      }
      case 2: {
        if (size <= targets_.stops) return false;
        const int k = position(rng);
        const bool had_stop = c->stop_after[k];
        c->trips.erase(c->trips.begin() + k);
        c->stop_after.erase(c->stop_after.begin() + k);
        c->stop_after.back() = true;
        if (had_stop && k < size - 1) {
          // Keep the number of stops: give the removed stop to a rolling joint.
          std::vector<int> rolls;
          for (int j = 0; j + 1 < size - 1; ++j)
            if (!c->stop_after[j]) rolls.push_back(j);
          if (rolls.empty()) return false;
          c->stop_after[rolls[uniform_index(rng, rolls.size())]] = true;
        }
        return true;
      }
      default: {
        const int k = position(rng);  // insert after k
        const int cls = draw_class(rng, static_cast<int>(pool_[c->trips[k]].micro_trip_class), kNoTilt);
        c->trips.insert(c->trips.begin() + k + 1, draw_trip_of_class(rng, cls));
        // The new joint after it is rolling unless it became the last micro-trip.
        c->stop_after.insert(c->stop_after.begin() + k + 1, false);
        c->stop_after.back() = true;
        if (k + 1 == size) {
          // Inserted at the end: the old last joint keeps its stop only if the count allows.
          c->stop_after[k] = false;
        }
        return true;
      }
    }
  }

  Evaluation evaluate(const Candidate& c) const {
    Evaluation e;
    const int n = static_cast<int>(c.trips.size());
    const auto trip = [&](int k) -> const MicroTrip& { return pool_[c.trips[k]]; };
    // Speed where micro-trip k joins k + 1 when that joint is rolling.
    const auto join_speed_mps = [&](int k) {
      return kRollingJoinFraction * std::min(trip(k).mean_driving_speed_kmh, trip(k + 1).mean_driving_speed_kmh) /
             units::kKmhPerMps;
    };
    // Driving periods of the synthesized micro-trips, and the weights of the stop periods
    // (the sources' stop lengths there).
    std::vector<std::vector<double>> runs(1);
    std::vector<double> stop_weights = {static_cast<double>(std::max(trip(0).stop_samples, 1))};
    for (int k = 0; k < n; ++k) {
      const auto& v = trip(k).driving_speed_mps;
      int first = 0;
      int last = static_cast<int>(v.size()) - 1;
      if (k > 0 && !c.stop_after[k - 1]) {
        const double join = join_speed_mps(k - 1);
        while (v[first] < join) ++first;
      }
      if (!c.stop_after[k]) {
        const double join = join_speed_mps(k);
        while (v[last] < join) --last;
      }
      runs.back().insert(runs.back().end(), v.begin() + first, v.begin() + last + 1);
      if (c.stop_after[k]) {
        stop_weights.push_back(static_cast<double>(std::max(trip(k).following_stop_samples, 1)));
        if (k + 1 < n) runs.emplace_back();
      }
    }
    if (static_cast<int>(runs.size()) != targets_.stops) {
      e.failure_kind = e.why_infeasible = "internal: stop count";
      return e;
    }
    // Driving time: every run stretched or compressed by the same factor.
    std::vector<double> lengths;
    int raw_driving = 0;
    for (const auto& r : runs) {
      lengths.push_back(static_cast<double>(r.size()));
      raw_driving += static_cast<int>(r.size());
    }
    e.time_scale = static_cast<double>(driving_samples_) / raw_driving;
    if (std::fabs(std::log(e.time_scale)) > std::log1p(kMaxTimeScaleDeviation)) {
      e.failure_kind = "the micro-trips' driving time needs a time scale beyond ±10 %";
      e.why_infeasible = "driving time " + std::to_string(raw_driving) +
                         " s of the micro-trips needs a time scale of " + number(e.time_scale);
      return e;
    }
    const std::vector<int> run_lengths = split_proportionally(driving_samples_ - targets_.stops, lengths, 0);
    const std::vector<int> stop_lengths = split_proportionally(stop_samples_, stop_weights, 1);

    std::vector<double>& speed = e.speed_mps;
    speed.reserve(total_samples_);
    // Per driving period: where it lies in `speed`, its distance and top speed (unscaled).
    struct Span {
      size_t begin = 0, end = 0;
      double distance_m = 0, max_mps = 0, min_mps = 0;
    };
    std::vector<Span> spans;
    double raw_distance_m = 0;
    for (size_t m = 0; m <= runs.size(); ++m) {
      speed.insert(speed.end(), stop_lengths[m], 0.0);
      if (m == runs.size()) break;
      // +1: each run has at least one sample (the split above shares out the rest).
      const std::vector<double> run = resample_run(runs[m], run_lengths[m] + 1);
      Span span;
      span.begin = speed.size();
      span.min_mps = std::numeric_limits<double>::infinity();
      for (double v : run) {
        span.distance_m += v * kSamplePeriod_s;  // trapezoid with standing (0) ends = sum
        span.max_mps = std::max(span.max_mps, v);
        span.min_mps = std::min(span.min_mps, v);
      }
      speed.insert(speed.end(), run.begin(), run.end());
      span.end = speed.size();
      raw_distance_m += span.distance_m;
      spans.push_back(span);
    }
    // Speed scales. With one driving period, one scale for the distance. With more, the
    // period holding the top speed is scaled to the max speed exactly and all others by
    // one common scale for the distance; stops separate them, so no joint sees two scales.
    const size_t peak =
        static_cast<size_t>(std::max_element(spans.begin(), spans.end(),
                                             [](const Span& a, const Span& b) { return a.max_mps < b.max_mps; }) -
                            spans.begin());
    const double target_max_mps = targets_.max_speed_kmh / units::kKmhPerMps;
    if (spans.size() == 1) {
      e.speed_scale = e.peak_speed_scale = targets_.distance_m / raw_distance_m;
    } else {
      e.peak_speed_scale = target_max_mps / spans[peak].max_mps;
      const double rest_distance_m = raw_distance_m - spans[peak].distance_m;
      e.speed_scale = (targets_.distance_m - e.peak_speed_scale * spans[peak].distance_m) / rest_distance_m;
      if (!(e.speed_scale > 0.0)) {
        e.failure_kind = e.why_infeasible = "the micro-trip with the max speed alone is longer than the distance";
        return e;
      }
      for (size_t m = 0; m < spans.size(); ++m) {
        if (m != peak && spans[m].max_mps * e.speed_scale > target_max_mps) {
          e.failure_kind = e.why_infeasible = "scaled for the distance, another micro-trip exceeds the max speed";
          return e;
        }
      }
    }
    for (const double scale : {e.speed_scale, e.peak_speed_scale}) {
      if (std::fabs(std::log(scale)) > std::log1p(kMaxSpeedScaleDeviation)) {
        e.failure_kind = "distance and max speed need a speed scale beyond ±25 %";
        e.why_infeasible = "distance " + number(raw_distance_m / units::kMetresPerKm) + " km and top speed " +
                           number(kmh(spans[peak].max_mps)) + " km/h of the micro-trips need a speed scale of " +
                           number(scale);
        return e;
      }
    }
    for (size_t m = 0; m < spans.size(); ++m) {
      const double scale = m == peak ? e.peak_speed_scale : e.speed_scale;
      if (spans[m].min_mps * scale < kStandingBelow_mps) {
        e.failure_kind = e.why_infeasible = "a moving sample would fall below 0.1 km/h";
        return e;
      }
      for (size_t i = spans[m].begin; i < spans[m].end; ++i) speed[i] *= scale;
    }
    double max_mps = 0, max_rise_mps = 0, max_fall_mps = 0;
    for (size_t i = 0; i < speed.size(); ++i) {
      max_mps = std::max(max_mps, speed[i]);
      if (i > 0) {
        max_rise_mps = std::max(max_rise_mps, speed[i] - speed[i - 1]);
        max_fall_mps = std::max(max_fall_mps, speed[i - 1] - speed[i]);
      }
    }
    if (max_rise_mps / kSamplePeriod_s > bound_.max_acceleration_mps2 - kAccelerationMargin_mps2 ||
        max_fall_mps / kSamplePeriod_s > bound_.max_deceleration_mps2 - kAccelerationMargin_mps2) {
      e.failure_kind = e.why_infeasible = "scaled accelerations beyond the sources'";
      return e;
    }
    e.max_speed_kmh = kmh(max_mps);
    e.feasible = true;
    e.cost = std::fabs(e.max_speed_kmh - targets_.max_speed_kmh) / targets_.max_speed_kmh +
             kDistortionCostWeight * (std::fabs(std::log(e.speed_scale)) + std::fabs(std::log(e.peak_speed_scale)) +
                                      std::fabs(std::log(e.time_scale)));
    return e;
  }

  static constexpr std::array<double, kMicroTripClassCount> kNoTilt = {1.0, 1.0, 1.0, 1.0};

 private:
  const std::vector<MicroTrip>& pool_;
  const MicroTripMarkovChain& chain_;
  const SynthTargets& targets_;
  AccelerationRange bound_;
  std::array<std::vector<size_t>, kMicroTripClassCount> by_class_;
  int total_samples_ = 0;
  int stop_samples_ = 0;
  int driving_samples_ = 0;
};

// Grade of each interval (ending at sample i) and altitude of each sample, from a random
// smooth profile over distance scaled to `rms_grade_pct`. Standing intervals have no
// run: grade 0, altitude unchanged.
void add_altitude_profile(const std::vector<double>& speed_mps, double rms_grade_pct, uint64_t seed,
                          std::vector<double>* grade_frac, std::vector<double>* altitude_m) {
  const size_t n = speed_mps.size();
  grade_frac->assign(n, 0.0);
  altitude_m->assign(n, 0.0);
  if (rms_grade_pct <= 0.0) return;
  std::seed_seq seq{seed, kAltitudeStream};
  std::mt19937_64 rng(seq);
  std::array<double, kHillComponents> wavenumber_per_m{}, amp{}, phi{};
  for (int k = 0; k < kHillComponents; ++k) {
    wavenumber_per_m[k] =
        2.0 * units::kPi /
        std::exp(uniform_real(rng, std::log(kShortestHillWavelength_m), std::log(kLongestHillWavelength_m)));
    amp[k] = uniform_real(rng, kMinHillAmplitude, kMaxHillAmplitude);
    phi[k] = uniform_real(rng, 0.0, 2.0 * units::kPi);
  }
  // Altitude = integral of grade sum a_k cos(w_k x + phi_k) over distance x.
  const auto unscaled_altitude_m = [&](double x_m) {
    double h = 0;
    for (int k = 0; k < kHillComponents; ++k)
      h += amp[k] / wavenumber_per_m[k] * std::sin(wavenumber_per_m[k] * x_m + phi[k]);
    return h;
  };
  const double h0 = unscaled_altitude_m(0.0);
  double x_m = 0, squared_sum = 0, run_sum = 0;
  std::vector<double> run_m(n, 0.0);
  for (size_t i = 1; i < n; ++i) {
    run_m[i] = 0.5 * (speed_mps[i - 1] + speed_mps[i]) * kSamplePeriod_s;
    x_m += run_m[i];
    (*altitude_m)[i] = unscaled_altitude_m(x_m) - h0;
    if (run_m[i] > 0.0) {
      (*grade_frac)[i] = ((*altitude_m)[i] - (*altitude_m)[i - 1]) / run_m[i];
      squared_sum += (*grade_frac)[i] * (*grade_frac)[i] * run_m[i];
      run_sum += run_m[i];
    } else {
      (*altitude_m)[i] = (*altitude_m)[i - 1];
    }
  }
  if (run_sum <= 0.0) return;
  const double scale = rms_grade_pct / units::kPercentPerFraction / std::sqrt(squared_sum / run_sum);
  for (size_t i = 0; i < n; ++i) {
    (*grade_frac)[i] = round_to((*grade_frac)[i] * scale, kGradeStepsPerFrac);
    (*altitude_m)[i] *= scale;
  }
  grade_frac->front() = (*grade_frac)[1];  // the first sample starts on the first interval's road
}

double rms_grade_pct_of(const DriveCycle& cycle) {
  double squared_sum = 0, run_sum = 0;
  for (size_t i = 1; i < cycle.time_s.size(); ++i) {
    const double run_m = 0.5 * (cycle.speed_mps[i - 1] + cycle.speed_mps[i]) * (cycle.time_s[i] - cycle.time_s[i - 1]);
    squared_sum += cycle.grade_frac[i] * cycle.grade_frac[i] * run_m;
    run_sum += run_m;
  }
  return run_sum > 0 ? units::kPercentPerFraction * std::sqrt(squared_sum / run_sum) : 0.0;
}

void require(bool ok, const std::string& message) {
  if (!ok) throw Error(ErrorCode::kConfig, "cycle synth: " + message);
}

}  // namespace

const std::vector<std::string>& default_synth_source_cycles() {
  static const std::vector<std::string> names = {"artemis_urban", "artemis_rural", "artemis_motorway_150", "udds",
                                                 "tsdc_trip42648_grade"};
  return names;
}

MicroTripClass classify_micro_trip(double mean_driving_speed_kmh) {
  if (mean_driving_speed_kmh < kCongestedBelowKmh) return MicroTripClass::kCongested;
  if (mean_driving_speed_kmh < kUrbanBelowKmh) return MicroTripClass::kUrban;
  if (mean_driving_speed_kmh < kSuburbanBelowKmh) return MicroTripClass::kSuburban;
  return MicroTripClass::kFast;
}

const char* micro_trip_class_name(MicroTripClass c) {
  switch (c) {
    case MicroTripClass::kCongested:
      return "congested";
    case MicroTripClass::kUrban:
      return "urban";
    case MicroTripClass::kSuburban:
      return "suburban";
    case MicroTripClass::kFast:
      return "fast";
  }
  return "?";
}

std::vector<MicroTrip> extract_micro_trips(const DriveCycle& cycle) {
  if (cycle.duration_s() < kSamplePeriod_s) {
    throw Error(ErrorCode::kInput, "micro-trips of cycle '" + cycle.name + "': shorter than 1 s");
  }
  const std::vector<double> v = sample_cycle(cycle, units::kWholeNanosecondsPerSecond).speed_mps;
  const size_t n = v.size();
  std::vector<MicroTrip> trips;
  size_t i = 0;
  while (i < n) {
    const size_t stop_begin = i;
    while (i < n && is_standing(v[i])) ++i;
    const size_t move_begin = i;
    while (i < n && !is_standing(v[i])) ++i;
    if (i == move_begin || i == n) break;  // no driving left, or the cycle ends moving
    size_t next = i;
    while (next < n && is_standing(v[next])) ++next;
    MicroTrip t;
    t.source = cycle.name;
    t.index = static_cast<int>(trips.size());
    t.stop_samples = static_cast<int>(move_begin - stop_begin);
    t.following_stop_samples = static_cast<int>(next - i);
    t.driving_speed_mps.assign(v.begin() + move_begin, v.begin() + i);
    for (double s : t.driving_speed_mps) {
      t.distance_m += s * kSamplePeriod_s;
      t.max_speed_kmh = std::max(t.max_speed_kmh, kmh(s));
    }
    t.mean_driving_speed_kmh = kmh(t.distance_m / (t.driving_speed_mps.size() * kSamplePeriod_s));
    t.micro_trip_class = classify_micro_trip(t.mean_driving_speed_kmh);
    trips.push_back(std::move(t));
  }
  return trips;
}

AccelerationRange acceleration_range(const DriveCycle& cycle) {
  AccelerationRange range;
  if (cycle.duration_s() < kSamplePeriod_s) return range;
  const std::vector<double> v = sample_cycle(cycle, units::kWholeNanosecondsPerSecond).speed_mps;
  for (size_t i = 1; i < v.size(); ++i) {
    range.max_acceleration_mps2 = std::max(range.max_acceleration_mps2, (v[i] - v[i - 1]) / kSamplePeriod_s);
    range.max_deceleration_mps2 = std::max(range.max_deceleration_mps2, (v[i - 1] - v[i]) / kSamplePeriod_s);
  }
  return range;
}

MicroTripMarkovChain estimate_markov_chain(const std::vector<std::vector<MicroTrip>>& trips_by_source) {
  MicroTripMarkovChain chain;
  std::array<std::array<double, kMicroTripClassCount>, kMicroTripClassCount> counts{};
  std::array<double, kMicroTripClassCount> class_counts{};
  for (auto& row : counts) row.fill(kTransitionPseudoCount);
  class_counts.fill(kTransitionPseudoCount);
  for (const auto& trips : trips_by_source) {
    for (size_t k = 0; k < trips.size(); ++k) {
      const int c = static_cast<int>(trips[k].micro_trip_class);
      ++chain.trips[c];
      class_counts[c] += 1.0;
      if (k + 1 < trips.size()) counts[c][static_cast<int>(trips[k + 1].micro_trip_class)] += 1.0;
    }
  }
  const double total = std::accumulate(class_counts.begin(), class_counts.end(), 0.0);
  for (int i = 0; i < kMicroTripClassCount; ++i) {
    chain.initial[i] = class_counts[i] / total;
    const double row = std::accumulate(counts[i].begin(), counts[i].end(), 0.0);
    for (int j = 0; j < kMicroTripClassCount; ++j) chain.transition[i][j] = counts[i][j] / row;
  }
  return chain;
}

void validate_synth_targets(const SynthTargets& t) {
  require(is_whole(t.total_time_s) && t.total_time_s >= 2,
          "total time " + number(t.total_time_s) + " s; allowed: a whole number of seconds >= 2 (1 Hz table)");
  require(is_whole(t.stop_time_s) && t.stop_time_s >= 1,
          "stop time " + number(t.stop_time_s) + " s; allowed: a whole number of seconds >= 1");
  require(t.stops >= 1, "stops " + std::to_string(t.stops) + "; allowed: >= 1 (the cycle ends at rest)");
  // N stops need N + 1 stop periods (the start, after each driving period) of >= 1 s each.
  require(t.stop_time_s >= t.stops + 1, "stop time " + number(t.stop_time_s) + " s for " + std::to_string(t.stops) +
                                            " stops; allowed: >= stops + 1 s (one standing second at the start "
                                            "and at each stop)");
  const double driving_time_s = t.total_time_s - t.stop_time_s + kSamplePeriod_s;
  require(t.stop_time_s < t.total_time_s && driving_time_s >= t.stops,
          "stop time " + number(t.stop_time_s) + " s of a total of " + number(t.total_time_s) +
              " s leaves too little driving for " + std::to_string(t.stops) +
              " stops; allowed: total - stop time >= stops - 1 s");
  require(std::isfinite(t.distance_m) && t.distance_m > 0,
          "distance " + number(t.distance_m / units::kMetresPerKm) + " km; allowed: > 0");
  require(std::isfinite(t.max_speed_kmh) && t.max_speed_kmh > 0,
          "max speed " + number(t.max_speed_kmh) + " km/h; allowed: > 0");
  require(std::isfinite(t.hilliness_rms_grade_pct) && t.hilliness_rms_grade_pct >= 0 &&
              t.hilliness_rms_grade_pct <= kMaxHillinessRmsGradePct,
          "hilliness " + number(t.hilliness_rms_grade_pct) + " % RMS grade; allowed: 0 ... " +
              number(kMaxHillinessRmsGradePct));
  const double to_kmh = units::kSecondsPerHour / units::kMetresPerKm;
  const double average_kmh = t.distance_m / t.total_time_s * to_kmh;
  const double average_driving_kmh = t.distance_m / driving_time_s * to_kmh;
  const auto agrees = [](double given, double implied) {
    return std::fabs(given - implied) <= kSynthTolerance * implied;
  };
  if (t.average_speed_kmh) {
    require(agrees(*t.average_speed_kmh, average_kmh),
            "average speed " + number(*t.average_speed_kmh) +
                " km/h contradicts distance / total time = " + number(t.distance_m / units::kMetresPerKm) + " km / " +
                number(t.total_time_s) + " s = " + number(average_kmh) + " km/h; allowed: within 5 % of it");
  }
  if (t.average_driving_speed_kmh) {
    require(agrees(*t.average_driving_speed_kmh, average_driving_kmh),
            "average driving speed " + number(*t.average_driving_speed_kmh) +
                " km/h contradicts distance / driving time = " + number(t.distance_m / units::kMetresPerKm) + " km / " +
                number(driving_time_s) + " s = " + number(average_driving_kmh) + " km/h; allowed: within 5 % of it");
  }
  require(t.max_speed_kmh > average_driving_kmh,
          "max speed " + number(t.max_speed_kmh) + " km/h is not above the average driving speed " +
              number(average_driving_kmh) + " km/h (distance / driving time); allowed: > it");
}

SynthResult synthesize_cycle(const std::vector<DriveCycle>& sources, const SynthTargets& targets, uint64_t seed,
                             const std::string& name) {
  validate_synth_targets(targets);
  std::vector<std::vector<MicroTrip>> by_source;
  std::vector<MicroTrip> pool;
  AccelerationRange bound;
  for (const auto& source : sources) {
    by_source.push_back(extract_micro_trips(source));
    pool.insert(pool.end(), by_source.back().begin(), by_source.back().end());
    const AccelerationRange r = acceleration_range(source);
    bound.max_acceleration_mps2 = std::max(bound.max_acceleration_mps2, r.max_acceleration_mps2);
    bound.max_deceleration_mps2 = std::max(bound.max_deceleration_mps2, r.max_deceleration_mps2);
  }
  if (pool.empty()) throw Error(ErrorCode::kInput, "cycle synth: the source cycles have no micro-trips (no stops)");
  const MicroTripMarkovChain chain = estimate_markov_chain(by_source);
  const Synthesizer synth(pool, chain, targets, bound);

  std::seed_seq seq{seed, kTraceStream};
  std::mt19937_64 rng(seq);
  Candidate best;
  Evaluation best_eval;
  // Why walks failed: kind -> (count, an example with figures), for the error message.
  std::map<std::string, std::pair<int, std::string>> failures;
  for (int a = 0; a < kWalkCandidates; ++a) {
    std::array<double, kMicroTripClassCount> tilt = Synthesizer::kNoTilt;
    if (a > 0) {
      for (double& w : tilt) w = std::exp(uniform_real(rng, -kMaxLogTilt, kMaxLogTilt));
    }
    Candidate c = synth.walk(rng, tilt);
    Evaluation e = synth.evaluate(c);
    if (!e.feasible) {
      auto& f = failures[e.failure_kind];
      ++f.first;
      f.second = e.why_infeasible;
    }
    if (e.cost < best_eval.cost) {
      best = std::move(c);
      best_eval = std::move(e);
    }
  }
  if (best_eval.feasible) {
    for (int step = 0; step < kRefinementSteps; ++step) {
      Candidate c = best;
      if (!synth.mutate(rng, &c)) continue;
      int stops = 0;
      for (bool s : c.stop_after) stops += s ? 1 : 0;
      if (stops != targets.stops) continue;
      Evaluation e = synth.evaluate(c);
      if (e.cost < best_eval.cost) {
        best = std::move(c);
        best_eval = std::move(e);
      }
    }
  }
  std::string commonest = "no candidate";
  int commonest_count = 0;
  for (const auto& [kind, f] : failures) {
    if (f.first > commonest_count) {
      commonest_count = f.first;
      commonest = f.second + ", in " + std::to_string(f.first) + " of " + std::to_string(kWalkCandidates) + " walks";
    }
  }
  const double max_speed_error =
      best_eval.feasible ? std::fabs(best_eval.max_speed_kmh - targets.max_speed_kmh) / targets.max_speed_kmh : 1.0;
  if (!best_eval.feasible || max_speed_error > kSynthTolerance) {
    throw Error(ErrorCode::kConfig,
                "cycle synth: no sequence of the sources' micro-trips meets the targets within 5 % (" +
                    (best_eval.feasible ? "best max speed " + number(best_eval.max_speed_kmh) + " km/h for " +
                                              number(targets.max_speed_kmh) + " km/h"
                                        : commonest) +
                    "); allowed: targets a mix of the source cycles' driving can reach within speed scales of "
                    "±25 % and a time scale of ±10 %");
  }

  SynthResult result;
  result.speed_scale = best_eval.speed_scale;
  result.peak_speed_scale = best_eval.peak_speed_scale;
  result.time_scale = best_eval.time_scale;
  result.source_micro_trips = static_cast<int>(best.trips.size());
  for (int t : best.trips) ++result.class_counts[static_cast<int>(pool[t].micro_trip_class)];
  result.sources_acceleration = bound;
  DriveCycle& cycle = result.cycle;
  cycle.name = name;
  const size_t n = best_eval.speed_mps.size();
  for (size_t i = 0; i < n; ++i) {
    cycle.time_s.push_back(static_cast<double>(i) * kSamplePeriod_s);
    // Stored as the CSV holds it (km/h to 1e-4, then times 1/3.6 exactly as load_cycle_csv
    // converts), so the written file reads back to this very cycle.
    cycle.speed_mps.push_back(round_to(kmh(best_eval.speed_mps[i]), kSpeedStepsPerKmh) * (1.0 / units::kKmhPerMps));
  }
  add_altitude_profile(cycle.speed_mps, targets.hilliness_rms_grade_pct, seed, &cycle.grade_frac, &result.altitude_m);
  result.achieved = cycle_stats(cycle);
  result.rms_grade_pct = rms_grade_pct_of(cycle);
  return result;
}

std::string synth_cycle_csv(const SynthResult& result, const std::vector<std::string>& comment_lines) {
  std::string out;
  for (const auto& line : comment_lines) out += "# " + line + "\n";
  out += "time_s,speed_kmh,speed_mps,grade_frac,rel_altitude_m\n";
  const DriveCycle& c = result.cycle;
  char buffer[128];
  for (size_t i = 0; i < c.time_s.size(); ++i) {
    std::snprintf(buffer, sizeof buffer, "%.0f,%.4f,%.6f,%.7f,%.3f\n", c.time_s[i], kmh(c.speed_mps[i]), c.speed_mps[i],
                  c.grade_frac[i], result.altitude_m[i]);
    out += buffer;
  }
  return out;
}

}  // namespace phevsim
