#include "hwall/geometry/angles.hpp"

#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

namespace {

using hwall::geometry::angleDifference;
using hwall::geometry::angularDistance;
using hwall::geometry::degToRad;
using hwall::geometry::kPi;
using hwall::geometry::kTwoPi;
using hwall::geometry::radToDeg;
using hwall::geometry::wrapToPi;

TEST(WrapToPi, InRangeAnglesAreReturnedBitForBit) {
  for (const double a : {0.0, -0.0, 1e-300, -1e-300, 1.0, -1.0, 3.0, -3.0, kPi,
                         std::nextafter(-kPi, 0.0)}) {
    EXPECT_EQ(wrapToPi(a), a) << a;
  }
}

TEST(WrapToPi, MinusPiMapsToPlusPi) {
  EXPECT_EQ(wrapToPi(-kPi), kPi);
  EXPECT_EQ(wrapToPi(kPi), kPi);
  // 3 kPi is rounded, so it lands within an ulp of one end or the other, never outside.
  EXPECT_NEAR(std::fabs(wrapToPi(3.0 * kPi)), kPi, 1e-15);
}

TEST(WrapToPi, JustPastPiWrapsToJustAboveMinusPi) {
  const double past = std::nextafter(kPi, 10.0);
  const double wrapped = wrapToPi(past);
  EXPECT_GT(wrapped, -kPi);
  EXPECT_NEAR(wrapped, -kPi, 1e-15);
}

TEST(WrapToPi, ResultIsInHalfOpenRangeAndCongruent) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> base(-kPi, kPi);
  std::uniform_int_distribution<int> turns(-1000, 1000);
  for (int n = 0; n < 100000; ++n) {
    const double a = base(rng);
    const double shifted = a + kTwoPi * turns(rng);
    const double w = wrapToPi(shifted);
    ASSERT_GT(w, -kPi) << shifted;
    ASSERT_LE(w, kPi) << shifted;
    // Congruent to a: the difference is a whole number of turns, up to the input's rounding.
    const double turns_off = (w - a) / kTwoPi;
    const double nearest = std::round(turns_off);
    ASSERT_NEAR(w - a, nearest * kTwoPi, 1e-11) << shifted;
    if (nearest != 0.0) {
      // Only possible right at the wrap, where a and w sit at opposite ends.
      ASSERT_NEAR(std::fabs(a), kPi, 1e-11) << shifted;
    }
  }
}

TEST(WrapToPi, NonFiniteGivesNaN) {
  EXPECT_TRUE(std::isnan(wrapToPi(std::numeric_limits<double>::quiet_NaN())));
  EXPECT_TRUE(std::isnan(wrapToPi(std::numeric_limits<double>::infinity())));
  EXPECT_TRUE(std::isnan(wrapToPi(-std::numeric_limits<double>::infinity())));
}

TEST(AngleDifference, ShortestSignedRotationAcrossTheWrap) {
  // From -179 deg to 175 deg is -6 deg (clockwise across the wrap), not +354.
  EXPECT_NEAR(radToDeg(angleDifference(degToRad(175.0), degToRad(-179.0))), -6.0, 1e-12);
  EXPECT_NEAR(radToDeg(angleDifference(degToRad(-179.0), degToRad(175.0))), 6.0, 1e-12);
  EXPECT_NEAR(radToDeg(angleDifference(degToRad(30.0), degToRad(10.0))), 20.0, 1e-12);
  // A half turn is +pi, whichever way round.
  EXPECT_EQ(angleDifference(kPi, 0.0), kPi);
  EXPECT_EQ(angleDifference(0.0, kPi), kPi);
}

TEST(AngularDistance, SymmetricAndAtMostPi) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> any(-20.0, 20.0);
  for (int n = 0; n < 10000; ++n) {
    const double a = any(rng);
    const double b = any(rng);
    const double dist = angularDistance(a, b);
    ASSERT_GE(dist, 0.0);
    ASSERT_LE(dist, kPi);
    ASSERT_NEAR(dist, angularDistance(b, a), 1e-12);
  }
  EXPECT_NEAR(angularDistance(degToRad(-170.0), degToRad(175.0)), degToRad(15.0), 1e-12);
}

TEST(DegreesRadians, RoundTrip) {
  EXPECT_DOUBLE_EQ(degToRad(180.0), kPi);
  EXPECT_DOUBLE_EQ(radToDeg(kPi / 2.0), 90.0);
  EXPECT_DOUBLE_EQ(radToDeg(degToRad(-45.0)), -45.0);
}

}  // namespace
