#include "hotfire/client/backoff.h"

#include <gtest/gtest.h>

namespace hotfire::client {
namespace {

const absl::Time kT0 = absl::FromUnixSeconds(1'700'000'000);

TEST(BackoffTest, DelaysDoubleFromInitialUpToTheCap) {
  absl::StatusOr<Backoff> b = Backoff::Create(
      {.initial = absl::Milliseconds(100), .max = absl::Milliseconds(700), .multiplier = 2, .give_up_after = absl::Hours(1)});
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_EQ(b->NextDelay(kT0), absl::Milliseconds(100));
  EXPECT_EQ(b->NextDelay(kT0), absl::Milliseconds(200));
  EXPECT_EQ(b->NextDelay(kT0), absl::Milliseconds(400));
  EXPECT_EQ(b->NextDelay(kT0), absl::Milliseconds(700));
  EXPECT_EQ(b->NextDelay(kT0), absl::Milliseconds(700));
  EXPECT_EQ(b->failures(), 5);
}

TEST(BackoffTest, ResetStartsAgainFromInitial) {
  absl::StatusOr<Backoff> b = Backoff::Create({});
  ASSERT_TRUE(b.ok());
  b->NextDelay(kT0);
  b->NextDelay(kT0);
  b->Reset();
  EXPECT_EQ(b->failures(), 0);
  EXPECT_EQ(b->NextDelay(kT0), absl::Milliseconds(100));
}

TEST(BackoffTest, GivesUpOnceDownLongerThanGiveUpAfterSinceTheFirstFailure) {
  absl::StatusOr<Backoff> b = Backoff::Create({.give_up_after = absl::Seconds(30)});
  ASSERT_TRUE(b.ok());
  EXPECT_NE(b->NextDelay(kT0), absl::InfiniteDuration());
  EXPECT_NE(b->NextDelay(kT0 + absl::Seconds(30)), absl::InfiniteDuration());  // not longer yet
  EXPECT_EQ(b->NextDelay(kT0 + absl::Seconds(31)), absl::InfiniteDuration());
  b->Reset();  // an attach succeeded: the clock starts again at the next failure
  EXPECT_EQ(b->NextDelay(kT0 + absl::Seconds(100)), absl::Milliseconds(100));
}

TEST(BackoffTest, CreateNamesTheBadField) {
  EXPECT_EQ(Backoff::Create({.initial = absl::ZeroDuration()}).status().code(), absl::StatusCode::kInvalidArgument);
  const absl::Status max = Backoff::Create({.initial = absl::Seconds(2), .max = absl::Seconds(1)}).status();
  EXPECT_EQ(max.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(max.message().find("backoff.max"), absl::string_view::npos) << max;
  const absl::Status m = Backoff::Create({.multiplier = 0.5}).status();
  EXPECT_NE(m.message().find("backoff.multiplier: must be >= 1, got 0.5"), absl::string_view::npos) << m;
  EXPECT_EQ(Backoff::Create({.give_up_after = absl::Seconds(-1)}).status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace hotfire::client
