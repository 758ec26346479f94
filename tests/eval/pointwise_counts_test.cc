#include "hotfire/eval/pointwise_counts.h"

#include <cstdint>
#include <tuple>

#include "gtest/gtest.h"

namespace hotfire::eval {
namespace {

PointwiseCounts Counts(int64_t tp, int64_t fp, int64_t tn, int64_t fn) {
  return {.true_positives = tp, .false_positives = fp, .true_negatives = tn, .false_negatives = fn};
}

TEST(PointwiseCountsTest, ComputesRatiosFromCountsByHand) {
  const PointwiseCounts c = Counts(3, 1, 5, 2);
  EXPECT_EQ(c.total(), 11);
  EXPECT_DOUBLE_EQ(c.Precision(), 0.75);                   // 3 / 4
  EXPECT_DOUBLE_EQ(c.Recall(), 0.6);                       // 3 / 5
  EXPECT_DOUBLE_EQ(c.F1(), 6.0 / 9.0);                     // 2*3 / (6 + 1 + 2)
  EXPECT_DOUBLE_EQ(c.FalseAlarmRatePercent(), 100.0 / 6);  // 1 / (1 + 5)
  EXPECT_DOUBLE_EQ(c.MissedAlarmRatePercent(), 40.0);      // 2 / (2 + 3)
}

TEST(PointwiseCountsTest, ZeroDenominatorsTakeTheirIdealValue) {
  const PointwiseCounts none;
  EXPECT_EQ(none.Precision(), 1.0);
  EXPECT_EQ(none.Recall(), 1.0);
  EXPECT_EQ(none.F1(), 1.0);
  EXPECT_EQ(none.FalseAlarmRatePercent(), 0.0);
  EXPECT_EQ(none.MissedAlarmRatePercent(), 0.0);
}

TEST(PointwiseCountsTest, SilentDetectorOnAFaultHasPrecisionOneRecallZeroF1Zero) {
  const PointwiseCounts c = Counts(0, 0, 7, 5);
  EXPECT_EQ(c.Precision(), 1.0);
  EXPECT_EQ(c.Recall(), 0.0);
  EXPECT_EQ(c.F1(), 0.0);
  EXPECT_EQ(c.FalseAlarmRatePercent(), 0.0);
  EXPECT_EQ(c.MissedAlarmRatePercent(), 100.0);
}

TEST(PointwiseCountsTest, AlarmsOnAFaultFreeRunHaveRecallOneF1Zero) {
  const PointwiseCounts c = Counts(0, 4, 6, 0);
  EXPECT_EQ(c.Precision(), 0.0);
  EXPECT_EQ(c.Recall(), 1.0);
  EXPECT_EQ(c.F1(), 0.0);
  EXPECT_DOUBLE_EQ(c.FalseAlarmRatePercent(), 40.0);
  EXPECT_EQ(c.MissedAlarmRatePercent(), 0.0);
}

TEST(PointwiseCountsTest, PlusEqualsSumsEveryCount) {
  PointwiseCounts c = Counts(1, 2, 3, 4);
  c += Counts(10, 20, 30, 40);
  EXPECT_EQ(c, Counts(11, 22, 33, 44));
}

class PointwiseF1Test : public testing::TestWithParam<std::tuple<int, int, int>> {};

TEST_P(PointwiseF1Test, F1EqualsHarmonicMeanOfPrecisionAndRecall) {
  const auto [tp, fp, fn] = GetParam();
  const PointwiseCounts c = Counts(tp, fp, 100, fn);
  const double p = static_cast<double>(tp) / (tp + fp);
  const double r = static_cast<double>(tp) / (tp + fn);
  EXPECT_NEAR(c.F1(), 2 * p * r / (p + r), 1e-12);
}

INSTANTIATE_TEST_SUITE_P(Counts, PointwiseF1Test,
                         testing::Combine(testing::Values(1, 3, 250), testing::Values(0, 1, 17),
                                          testing::Values(0, 2, 999)));

}  // namespace
}  // namespace hotfire::eval
