#include "hotfire/eval/prediction_edges.h"

#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace hotfire::eval {
namespace {

using ::testing::ElementsAre;
using ::testing::IsEmpty;

constexpr int64_t kS = 1'000'000'000;
constexpr int64_t kEverything = std::numeric_limits<int64_t>::min();

// Sample times 0, 1, ..., n - 1 seconds.
std::vector<int64_t> Seconds(int64_t n) {
  std::vector<int64_t> t;
  for (int64_t i = 0; i < n; ++i) t.push_back(i * kS);
  return t;
}

TEST(PredictionEdgesTest, AnEpisodeGivesItsFirstSampleAndTheSampleAfterItsLast) {
  // y = 0 0 1 1 1 0 0 0 0 0: diff marks rows 2 (0 -> 1) and 5 (1 -> 0).
  EXPECT_THAT(PredictionEdgeTimes(Seconds(10), {{2 * kS, 4 * kS}}, kEverything), ElementsAre(2 * kS, 5 * kS));
}

TEST(PredictionEdgesTest, TouchingOrOverlappingEpisodesAreOneRunOfOnes) {
  // 2-4 and 5-6 touch (no 0 between them); 3-4 lies inside 2-4: y = 0 0 1 1 1 1 1 0 0 0.
  EXPECT_THAT(PredictionEdgeTimes(Seconds(10), {{5 * kS, 6 * kS}, {2 * kS, 4 * kS}, {3 * kS, 4 * kS}}, kEverything),
              ElementsAre(2 * kS, 7 * kS));
}

TEST(PredictionEdgesTest, EpisodeUpToTheLastSampleHasNoFallingEdge) {
  EXPECT_THAT(PredictionEdgeTimes(Seconds(5), {{3 * kS, 4 * kS}}, kEverything), ElementsAre(3 * kS));
}

TEST(PredictionEdgesTest, FirstScoredSampleIsNeverAnEdge) {
  // pandas' diff() is NaN on the first row, filled with 0: a series that starts at 1 has no
  // edge there, whether it is the recording's first sample or the first after scored_from.
  EXPECT_THAT(PredictionEdgeTimes(Seconds(6), {{0, 2 * kS}}, kEverything), ElementsAre(3 * kS));
  EXPECT_THAT(PredictionEdgeTimes(Seconds(6), {{1 * kS, 2 * kS}}, 2 * kS), ElementsAre(3 * kS));
  EXPECT_THAT(PredictionEdgeTimes(Seconds(6), {{1 * kS, 2 * kS}}, 4 * kS), IsEmpty());
}

TEST(PredictionEdgesTest, EpisodeBetweenTwoSamplesIsNotSeen) {
  // The series is sampled: an episode holding no sample time changes no row.
  EXPECT_THAT(PredictionEdgeTimes(Seconds(5), {{2 * kS + 1, 3 * kS - 1}}, kEverything), IsEmpty());
  EXPECT_THAT(PredictionEdgeTimes({}, {{0, kS}}, kEverything), IsEmpty());
}

// Against the definition written naively: y_i for every sample by scanning every episode, then
// the rows where y_i != y_{i-1}.
TEST(PredictionEdgesTest, MatchesANaiveDiffOfThePredictedSeriesOnRandomEpisodes) {
  for (uint32_t seed = 1; seed <= 20; ++seed) {
    std::mt19937 rng(seed);
    std::uniform_int_distribution<int64_t> start(0, 199), length(0, 15);
    std::vector<Episode> episodes;
    for (int k = 0; k < 12; ++k) {
      const int64_t s = start(rng);
      episodes.push_back({s * kS, (s + length(rng)) * kS});
    }
    const std::vector<int64_t> times = Seconds(200);
    const int64_t scored_from = 17 * kS;
    std::vector<int64_t> expected;
    bool have_previous = false, previous = false;
    for (int64_t t : times) {
      if (t < scored_from) continue;
      bool y = false;
      for (const Episode& e : episodes) y = y || (e.start_ns <= t && t <= e.end_ns);
      if (have_previous && y != previous) expected.push_back(t);
      previous = y;
      have_previous = true;
    }
    EXPECT_EQ(PredictionEdgeTimes(times, episodes, scored_from), expected) << "seed " << seed;
  }
}

}  // namespace
}  // namespace hotfire::eval
