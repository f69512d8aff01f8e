#include "plant/road_load.h"

#include <cmath>

#include "vehicle.pb.h"

namespace phevsim {

RoadLoadParams make_road_load_params(const config::RoadLoadSpec& spec) {
  RoadLoadParams p;
  p.air_density_kg_per_m3 = spec.air_density_kg_per_m3();
  if (spec.has_coast_down()) {
    p.coast_down = true;
    p.f0_N = spec.coast_down().f0_n();
    p.f1_N_per_mps = spec.coast_down().f1_n_per_mps();
    p.f2_N_per_mps2 = spec.coast_down().f2_n_per_mps2();
    p.test_mass_kg = spec.coast_down().test_mass_kg();
  } else {
    p.coast_down = false;
    const auto& ph = spec.physical();
    p.drag_coefficient = ph.drag_coefficient();
    p.frontal_area_m2 = ph.frontal_area_m2();
    p.rolling_coefficient = ph.rolling_coefficient();
    p.rolling_coefficient_per_mps = ph.rolling_coefficient_per_mps();
    p.rolling_coefficient_per_mps2 = ph.rolling_coefficient_per_mps2();
  }
  return p;
}

double road_load_force_N(const RoadLoadParams& p, double mass_kg, double speed_mps, double wind_mps, double grade_frac,
                         bool moving) {
  const double angle_rad = std::atan(grade_frac);
  const double grade_N = mass_kg * kGravity_mps2 * std::sin(angle_rad);  // eq. 2
  if (!moving) return grade_N;
  const double air_mps = speed_mps + wind_mps;
  const double air_term = air_mps * std::fabs(air_mps);  // drag follows the relative air speed's sign
  const double cos_angle = std::cos(angle_rad);
  if (p.coast_down) {
    const double mass_ratio = mass_kg / p.test_mass_kg;
    return (p.f0_N + p.f1_N_per_mps * speed_mps) * mass_ratio * cos_angle + p.f2_N_per_mps2 * air_term + grade_N;
  }
  const double aero_N = 0.5 * p.air_density_kg_per_m3 * p.frontal_area_m2 * p.drag_coefficient * air_term;  // eq. 4
  const double roll_N = mass_kg * kGravity_mps2 * cos_angle *
                        (p.rolling_coefficient + p.rolling_coefficient_per_mps * speed_mps +
                         p.rolling_coefficient_per_mps2 * speed_mps * speed_mps);  // eq. 5, wind-free rolling
  return aero_N + roll_N + grade_N;                                                // eq. 6
}

}  // namespace phevsim
