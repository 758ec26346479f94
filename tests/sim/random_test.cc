#include "hotfire/sim/random.h"

#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "gtest/gtest.h"

namespace hotfire::sim {
namespace {

// A second, deliberately different formulation of SplitMix64: output i (from 1) is the mixer
// applied to seed + i * gamma, computed directly rather than by advancing a state.
uint64_t ReferenceSplitMix64(uint64_t seed, uint64_t i) {
  uint64_t z = seed + i * 0x9E3779B97F4A7C15ULL;
  z ^= z >> 30;
  z *= 0xBF58476D1CE4E5B9ULL;
  z ^= z >> 27;
  z *= 0x94D049BB133111EBULL;
  z ^= z >> 31;
  return z;
}

// xoshiro256** transcribed from the published algorithm with named words, independent of the
// library's array-based code.
struct ReferenceXoshiro {
  uint64_t a, b, c, d;
  static uint64_t Rot(uint64_t x, unsigned k) { return (x << k) | (x >> (64u - k)); }
  uint64_t Next() {
    const uint64_t out = Rot(b * 5u, 7) * 9u;
    const uint64_t shifted = b << 17;
    c = c ^ a;
    d = d ^ b;
    b = b ^ c;
    a = a ^ d;
    c = c ^ shifted;
    d = Rot(d, 45);
    return out;
  }
};

TEST(SplitMix64Test, SeedZeroGivesThePublishedFirstOutputs) {
  SplitMix64 g(0);
  EXPECT_EQ(g.Next(), 0xE220A8397B1DCDAFULL);
  EXPECT_EQ(g.Next(), 0x6E789E6AA1B965F4ULL);
  EXPECT_EQ(g.Next(), 0x06C45D188009454FULL);
  EXPECT_EQ(g.Next(), 0xF88BB8A8724C81ECULL);
}

class SeededRandomTest : public ::testing::TestWithParam<uint64_t> {};

TEST_P(SeededRandomTest, SplitMix64MatchesDirectFormulation) {
  SplitMix64 g(GetParam());
  for (uint64_t i = 1; i <= 1000; ++i) ASSERT_EQ(g.Next(), ReferenceSplitMix64(GetParam(), i)) << i;
}

TEST_P(SeededRandomTest, XoshiroSeededBySplitMixMatchesReference) {
  const uint64_t seed = GetParam();
  ReferenceXoshiro ref{ReferenceSplitMix64(seed, 1), ReferenceSplitMix64(seed, 2),
                       ReferenceSplitMix64(seed, 3), ReferenceSplitMix64(seed, 4)};
  Random r(seed);
  for (int i = 0; i < 10000; ++i) ASSERT_EQ(r.NextU64(), ref.Next()) << i;
}

TEST_P(SeededRandomTest, UniformIsTopFiftyThreeBitsScaled) {
  Random a(GetParam());
  Random b(GetParam());
  for (int i = 0; i < 10000; ++i) {
    const uint64_t bits = b.NextU64() >> 11;
    const double u = a.Uniform();
    ASSERT_EQ(u, std::ldexp(static_cast<double>(bits), -53));
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
  }
}

TEST_P(SeededRandomTest, NormalHasStandardMoments) {
  Random r(GetParam());
  constexpr int kN = 1'000'000;
  double sum = 0, sum2 = 0, sum3 = 0, sum4 = 0;
  int beyond3 = 0;
  for (int i = 0; i < kN; ++i) {
    const double x = r.Normal();
    sum += x;
    sum2 += x * x;
    sum3 += x * x * x;
    sum4 += x * x * x * x;
    if (std::abs(x) > 3.0) ++beyond3;
  }
  const double mean = sum / kN;
  const double var = sum2 / kN - mean * mean;
  // Standard errors for N(0,1) and n = 1e6: mean 1e-3, variance sqrt(2/n) = 1.4e-3,
  // third moment sqrt(15/n) = 3.9e-3, fourth moment sqrt(96/n) = 9.8e-3. Bounds at ~5 sigma.
  EXPECT_NEAR(mean, 0.0, 5e-3);
  EXPECT_NEAR(var, 1.0, 7e-3);
  EXPECT_NEAR(sum3 / kN, 0.0, 2e-2);
  EXPECT_NEAR(sum4 / kN, 3.0, 5e-2);
  // P(|x| > 3) = 0.0026998; binomial standard error 5.2e-5.
  EXPECT_NEAR(static_cast<double>(beyond3) / kN, 0.0026998, 3e-4);
}

TEST_P(SeededRandomTest, SameSeedRepeatsDifferentSeedDiffers) {
  Random a(GetParam()), b(GetParam()), c(GetParam() + 1);
  int same_as_other_seed = 0;
  for (int i = 0; i < 1000; ++i) {
    const double x = a.Normal();
    ASSERT_EQ(x, b.Normal());
    if (x == c.Normal()) ++same_as_other_seed;
  }
  EXPECT_EQ(same_as_other_seed, 0);
}

TEST_P(SeededRandomTest, StreamsOfOneSeedAreNotShiftedCopies) {
  Random s0 = Random::ForStream(GetParam(), 0);
  Random s1 = Random::ForStream(GetParam(), 1);
  std::vector<uint64_t> first, second;
  for (int i = 0; i < 64; ++i) {
    first.push_back(s0.NextU64());
    second.push_back(s1.NextU64());
  }
  // No output of one stream appears among the other's first 64 (a shift would put them there).
  for (uint64_t x : first) {
    for (uint64_t y : second) ASSERT_NE(x, y);
  }
  Random again = Random::ForStream(GetParam(), 1);
  EXPECT_EQ(again.NextU64(), second[0]);
}

INSTANTIATE_TEST_SUITE_P(Seeds, SeededRandomTest,
                         ::testing::Values(0ULL, 1ULL, 42ULL, 0xFFFFFFFFFFFFFFFFULL));

TEST(RandomTest, XoshiroFromStateOneTwoThreeFourGivesPublishedOutputs) {
  // The reference implementation's outputs for state {1, 2, 3, 4}; the first two by hand:
  // rotl(2 * 5, 7) * 9 = 1280 * 9 = 11520, then s[1] becomes 2 ^ (3 ^ 1) = 0, so 0.
  Random r = Random::FromState({1, 2, 3, 4});
  EXPECT_EQ(r.NextU64(), 11520ULL);
  EXPECT_EQ(r.NextU64(), 0ULL);
  EXPECT_EQ(r.NextU64(), 1509978240ULL);
  EXPECT_EQ(r.NextU64(), 1215971899390074240ULL);
}

TEST(RandomTest, AllZeroStateIsReplacedBySeedZero) {
  Random zero = Random::FromState({0, 0, 0, 0});
  Random seed0(0);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(zero.NextU64(), seed0.NextU64());
}

}  // namespace
}  // namespace hotfire::sim
