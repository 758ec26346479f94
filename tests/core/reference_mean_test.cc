#include "hotfire/reference_mean.h"

#include <cmath>

#include <gtest/gtest.h>

namespace hotfire {
namespace {

TEST(ReferenceMeanTest, RollingMeanExcludesTheCurrentValue) {
  auto ref = ReferenceMean::Create({ReferenceKind::kRollingMean, 3, 0});
  ASSERT_TRUE(ref.ok());
  EXPECT_TRUE(std::isnan(ref->Step(1.0)));
  EXPECT_TRUE(std::isnan(ref->Step(2.0)));
  EXPECT_TRUE(std::isnan(ref->Step(3.0)));
  EXPECT_DOUBLE_EQ(ref->Step(10.0), 2.0);         // mean of 1, 2, 3
  EXPECT_DOUBLE_EQ(ref->Step(0.0), 5.0);          // mean of 2, 3, 10
  EXPECT_DOUBLE_EQ(ref->Step(0.0), 13.0 / 3.0);   // mean of 3, 10, 0
}

TEST(ReferenceMeanTest, CalibrationMeanSkipsThenFreezes) {
  auto ref = ReferenceMean::Create({ReferenceKind::kCalibrationMean, 2, 1});
  ASSERT_TRUE(ref.ok());
  EXPECT_TRUE(std::isnan(ref->Step(100.0)));  // skipped
  EXPECT_TRUE(std::isnan(ref->Step(4.0)));
  EXPECT_TRUE(std::isnan(ref->Step(6.0)));    // completes the calibration
  EXPECT_DOUBLE_EQ(ref->Step(50.0), 5.0);
  EXPECT_DOUBLE_EQ(ref->Step(-50.0), 5.0);    // frozen
}

TEST(ReferenceMeanTest, RejectsEmptyWindowAndNegativeSkip) {
  EXPECT_EQ(ReferenceMean::Create({ReferenceKind::kRollingMean, 0, 0}).status().code(),
            absl::StatusCode::kInvalidArgument);
  auto skip = ReferenceMean::Create({ReferenceKind::kCalibrationMean, 5, -1});
  EXPECT_EQ(skip.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(skip.status().message().find("reference_skip_samples"), absl::string_view::npos);
}

}  // namespace
}  // namespace hotfire
