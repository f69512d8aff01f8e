// Drive cycles: a speed trace (and grade) over time, the shipped library, user CSV
// files, constant-speed runs, statistics (paper Table 2) and sampling at the
// simulation step.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "plant/common/units.h"

namespace phevsim {

// A cycle as read: samples at strictly increasing times (any spacing).
struct DriveCycle {
  std::string name;
  std::vector<double> time_s;
  std::vector<double> speed_mps;
  std::vector<double> grade_frac;  // rise over run; 0 when the source has none
  double duration_s() const { return time_s.empty() ? 0.0 : time_s.back() - time_s.front(); }
};

// Reads a CSV with a `time_s` column, one of `speed_kmh` / `speed_mps`, and optionally
// one of `grade_frac`, `grade_pct`, `altitude_m`, `rel_altitude_m` (grade derived from
// altitude over distance). Rejects, with "file:line: ...", non-monotonic time, NaN or
// non-numeric cells, negative speed. Throws Error(kInput).
DriveCycle load_cycle_csv(const std::string& path);

// The shipped library (plant/data/cycles/*.csv): names are file stems.
std::string cycle_library_dir();
std::vector<std::string> library_cycle_names();
// Throws Error(kInput) listing the valid names when `name` is unknown.
DriveCycle library_cycle(const std::string& name);
// The CSV file of a library cycle (load_cycle_csv of it is library_cycle); throws as
// library_cycle does.
std::string library_cycle_file(const std::string& name);
// A cycle named by a user: a CSV file when the argument looks like a path (it contains
// a '/' or ends in ".csv"), else a library name. A bare word is never looked up in the
// working folder, so a stray file cannot shadow a library cycle.
bool names_cycle_file(const std::string& name_or_file);
DriveCycle named_cycle(const std::string& name_or_file);

// A start from rest at `ramp_mps2` up to `speed_kmh`, then held until `duration_s`.
DriveCycle constant_speed_cycle(double speed_kmh, double duration_s, double ramp_mps2);

// The cycle `times` times back to back.
DriveCycle repeat_cycle(const DriveCycle& cycle, int times);

// Below this speed the vehicle is standing (paper Table 2 stop definition, PROVENANCE.md).
constexpr double kStandingBelow_kmh = 0.1;
// Same threshold in m/s. Loaded km/h values are divided by units::kKmhPerMps exactly as here,
// so a 0.1 km/h sample compares equal to the threshold (moving), as in km/h.
constexpr double kStandingBelow_mps = kStandingBelow_kmh / units::kKmhPerMps;
// The one test of standing (cycle statistics, synthesis, the forecaster's dataset).
inline bool is_standing(double speed_mps) { return speed_mps < kStandingBelow_mps; }

// Paper Table 2. A stop is a transition from moving to standing (< 0.1 km/h),
// the final stop included; stop time counts standing time.
struct CycleStats {
  double distance_m = 0;
  double total_time_s = 0;
  double driving_time_s = 0;
  double stop_time_s = 0;
  double average_speed_kmh = 0;          // distance / total time
  double average_driving_speed_kmh = 0;  // distance / driving time
  double max_speed_kmh = 0;
  int stops = 0;
  double elevation_gain_m = 0;
  double elevation_loss_m = 0;
};
CycleStats cycle_stats(const DriveCycle& cycle);

// The cycle resampled at the simulation step (linear interpolation): sample k is at
// time k * step_ns. No lookup is needed inside a simulation step.
struct SampledCycle {
  std::string name;
  uint64_t step_ns = 0;
  uint64_t steps = 0;              // number of steps to simulate: samples - 1
  std::vector<double> speed_mps;   // steps + 1 samples
  std::vector<double> grade_frac;  // steps + 1 samples
  std::vector<double> distance_m;  // cumulative distance of the trace at each sample
};
SampledCycle sample_cycle(const DriveCycle& cycle, uint64_t step_ns);

}  // namespace phevsim
