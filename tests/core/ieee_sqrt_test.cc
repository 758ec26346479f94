// IeeeSqrt (ieee_sqrt.h): the per-sample square root must be std::sqrt's correctly rounded
// result bit for bit, and NaN (never a trap or an errno side effect the code relies on) below 0.
#include "hotfire/ieee_sqrt.h"

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>

#include "gtest/gtest.h"

namespace hotfire {
namespace {

uint64_t Bits(double x) { return std::bit_cast<uint64_t>(x); }

TEST(IeeeSqrtTest, SpecialValuesAreThoseOfIeee754) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(Bits(IeeeSqrt(0.0)), Bits(0.0));
  EXPECT_EQ(Bits(IeeeSqrt(-0.0)), Bits(-0.0));  // sqrt(-0) = -0
  EXPECT_EQ(IeeeSqrt(kInf), kInf);
  EXPECT_EQ(IeeeSqrt(4.0), 2.0);
  EXPECT_EQ(IeeeSqrt(0x1p-1074), 0x1p-537);  // the smallest subnormal, an exact square
  EXPECT_TRUE(std::isnan(IeeeSqrt(-1.0)));
  EXPECT_TRUE(std::isnan(IeeeSqrt(-kInf)));
  EXPECT_TRUE(std::isnan(IeeeSqrt(std::numeric_limits<double>::quiet_NaN())));
}

class IeeeSqrtBitsTest : public ::testing::TestWithParam<uint64_t> {};

// Random bit patterns cover every binade, subnormals and both signs.
TEST_P(IeeeSqrtBitsTest, MatchesStdSqrtBitForBit) {
  uint64_t state = GetParam();
  for (int i = 0; i < 200000; ++i) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    const double x = std::bit_cast<double>(state ^ (state >> 29));
    const double expected = std::sqrt(x);
    if (std::isnan(expected)) {
      ASSERT_TRUE(std::isnan(IeeeSqrt(x))) << x;
    } else {
      ASSERT_EQ(Bits(IeeeSqrt(x)), Bits(expected)) << x;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Seeds, IeeeSqrtBitsTest, ::testing::Values<uint64_t>(1, 99, 123456789));

}  // namespace
}  // namespace hotfire
