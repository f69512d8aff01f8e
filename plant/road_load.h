// Longitudinal road load, paper eqs. 2-6: aerodynamic drag with wind, rolling
// resistance and grade; or measured coast-down coefficients F0/F1/F2.
#pragma once

namespace phevsim {
namespace config {
class RoadLoadSpec;
}

struct RoadLoadParams {
  bool coast_down = true;
  // Coast-down form F = F0 + F1 v + F2 (v + v_wind)^2 at test_mass_kg; the rolling part
  // (F0, F1) scales with mass.
  double f0_N = 0;
  double f1_N_per_mps = 0;
  double f2_N_per_mps2 = 0;
  double test_mass_kg = 1;
  // Physical form, eqs. 4-5.
  double drag_coefficient = 0;
  double frontal_area_m2 = 0;
  double rolling_coefficient = 0;
  double rolling_coefficient_per_mps = 0;
  double rolling_coefficient_per_mps2 = 0;
  double air_density_kg_per_m3 = 1.2;
};

RoadLoadParams make_road_load_params(const config::RoadLoadSpec& spec);

constexpr double kGravity_mps2 = 9.80665;

// Resistance force against motion, N, for a vehicle of `mass_kg` moving forward at
// `speed_mps` (>= 0) into a head wind `wind_mps` on a grade `grade_frac` (rise/run).
// The speed-independent rolling term acts only when moving (eq. 3: A·(V > 0)); the
// grade force (eq. 2) acts always and may be negative downhill.
double road_load_force_N(const RoadLoadParams& p, double mass_kg, double speed_mps, double wind_mps, double grade_frac,
                         bool moving);

}  // namespace phevsim
