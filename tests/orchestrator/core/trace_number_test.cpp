// The trace's numbers (append_general) are printf's "%.<precision>g" byte for byte:
// checked against snprintf, the definition, on random doubles of every magnitude the
// trace meets and beyond, on values next to a rounding tie, on the carries (9.999995
// -> 10), at the switch between fixed and exponent notation, and on zeros, infinities
// and NaN.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <string>

#include "orchestrator/core/trace_writer.h"

namespace phevsim {
namespace {

std::string printf_g(double v, int precision) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*g,", precision, v);
  return buffer;
}

std::string fast_g(double v, int precision) {
  std::string out;
  append_general(out, v, precision);
  return out;
}

constexpr int kPrecisions[] = {1, 4, 6, 9, 12};

TEST(TraceNumber, RandomDoublesOfEveryMagnitudeAsPrintf) {
  std::mt19937_64 rng(19);
  std::uniform_real_distribution<double> mantissa(1.0, 10.0);
  std::uniform_int_distribution<int> exponent(-30, 30);
  constexpr int kValues = 400000;
  int mismatches = 0;
  for (int i = 0; i < kValues; ++i) {
    const double v = (i % 2 ? -1 : 1) * mantissa(rng) * std::pow(10.0, exponent(rng));
    for (int p : kPrecisions) {
      if (fast_g(v, p) != printf_g(v, p) && ++mismatches < 10) {
        ADD_FAILURE() << "%." << p << "g of " << printf_g(v, 17) << ": " << fast_g(v, p) << " != " << printf_g(v, p);
      }
    }
  }
  EXPECT_EQ(mismatches, 0);
}

TEST(TraceNumber, RandomBitPatternsAsPrintf) {
  std::mt19937_64 rng(2);
  int mismatches = 0;
  for (int i = 0; i < 200000; ++i) {
    const uint64_t bits = rng();
    double v;
    static_assert(sizeof v == sizeof bits);
    std::memcpy(&v, &bits, sizeof v);
    for (int p : kPrecisions) {
      if (fast_g(v, p) != printf_g(v, p) && ++mismatches < 10) {
        ADD_FAILURE() << "%." << p << "g: " << fast_g(v, p) << " != " << printf_g(v, p);
      }
    }
  }
  EXPECT_EQ(mismatches, 0);
}

// n + 1/2 units of the last digit kept, and the doubles around it: printf rounds the
// exact binary value (half to even only on an exact tie).
TEST(TraceNumber, ValuesNextToRoundingTiesAsPrintf) {
  std::mt19937_64 rng(7);
  int mismatches = 0;
  for (int p : {4, 6, 9}) {
    std::uniform_int_distribution<long long> digits(static_cast<long long>(std::pow(10, p - 1)),
                                                    static_cast<long long>(std::pow(10, p)) - 1);
    std::uniform_int_distribution<int> exponent(-8, 12);
    for (int i = 0; i < 50000; ++i) {
      const double tie = (static_cast<double>(digits(rng)) + 0.5) * std::pow(10.0, exponent(rng) - (p - 1));
      double v = tie;
      for (int step = 0; step < 3; ++step) v = std::nextafter(v, 0.0);
      for (int step = 0; step < 7; ++step, v = std::nextafter(v, 1e300)) {
        if (fast_g(v, p) != printf_g(v, p) && ++mismatches < 10) {
          ADD_FAILURE() << "%." << p << "g of " << printf_g(v, 17) << ": " << fast_g(v, p) << " != " << printf_g(v, p);
        }
      }
    }
  }
  EXPECT_EQ(mismatches, 0);
}

TEST(TraceNumber, CarriesNotationSwitchesAndSpecialValuesAsPrintf) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (double v : {0.0,       -0.0,     nan,       -nan,     inf,    -inf,          9.999995,
                   9.9999949, 99999.95, 999999.5,  999999.4, 0.0001, 0.00009999995, 0.000099999949,
                   1e-5,      123456.5, 1234567.0, 1e15,     1e16,   5e-324,        1.7e308,
                   0.5,       1.5,      2.5,       1e-300,   1e300,  100000.0,      1000000.0,
                   0.1,       0.2,      0.3}) {
    for (int p : kPrecisions) EXPECT_EQ(fast_g(v, p), printf_g(v, p)) << "%." << p << "g";
  }
}

}  // namespace
}  // namespace phevsim
