#include "hotfire/cmdline/seconds_flag.h"

#include <cmath>
#include <limits>

#include "gtest/gtest.h"

namespace hotfire::cmdline {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(SecondsFlagTest, ConvertsSecondsToTheDurationToTheNanosecond) {
  EXPECT_EQ(*SecondsFlag("drain_timeout_s", 1800, 0), absl::Minutes(30));
  EXPECT_EQ(*SecondsFlag("keepalive_s", 0.25, 0.001), absl::Milliseconds(250));
  EXPECT_EQ(*SecondsFlag("x_s", 1.5e-9, 0), absl::Nanoseconds(1) + absl::Nanoseconds(1) / 2);  // Abseil keeps quarter nanoseconds
  EXPECT_EQ(*SecondsFlag("x_s", 0, 0), absl::ZeroDuration());  // the minimum itself is accepted
}

TEST(SecondsFlagTest, InfinityMeansNeverOnlyWhereAllowed) {
  EXPECT_EQ(*SecondsFlag("max_connection_age_s", kInf, 0.001, Infinity::kAllowed), absl::InfiniteDuration());
  const absl::StatusOr<absl::Duration> refused = SecondsFlag("keepalive_s", kInf, 0.001);
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(refused.status().message(), "--keepalive_s: must be a number of seconds >= 0.001, got inf");
}

TEST(SecondsFlagTest, NamesTheFlagTheRangeAndTheValueOfABadOne) {
  EXPECT_EQ(SecondsFlag("drain_timeout_s", -1, 0, Infinity::kAllowed).status().message(),
            "--drain_timeout_s: must be a number of seconds >= 0 (or inf: never), got -1");
  EXPECT_EQ(SecondsFlag("timeout_s", 0, 0.001).status().message(),
            "--timeout_s: must be a number of seconds >= 0.001, got 0");
  EXPECT_EQ(SecondsFlag("idle_timeout_s", std::nan(""), 0, Infinity::kAllowed).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(SecondsFlag("idle_timeout_s", -kInf, 0, Infinity::kAllowed).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace hotfire::cmdline
