// Unit conversions used across phevsim: one definition each.
#pragma once

namespace phevsim::units {

constexpr double kPi = 3.14159265358979323846;
constexpr double kRadpsPerRpm = 2.0 * kPi / 60.0;
constexpr double kRpmPerRadps = 60.0 / (2.0 * kPi);
constexpr double kKmhPerMps = 3.6;
constexpr double kKelvinOffset = 273.15;  // K at 0 °C
constexpr double kSecondsPerHour = 3600.0;
constexpr double kJoulesPerKwh = 3.6e6;
constexpr double kWattsPerKw = 1e3;
constexpr double kNanosecondsPerSecond = 1e9;
// Multiply integer nanoseconds by this (not divide by the above): the one conversion
// every step length goes through, so that all layers compute the same double.
constexpr double kSecondsPerNanosecond = 1e-9;

}  // namespace phevsim::units
