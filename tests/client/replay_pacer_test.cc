#include "hotfire/client/replay_pacer.h"

#include <vector>

#include <gtest/gtest.h>

namespace hotfire::client {
namespace {

// A clock that moves only when told to, and records every sleep.
class FakeClock final : public Clock {
 public:
  explicit FakeClock(absl::Time now) : now_(now) {}
  absl::Time Now() override { return now_; }
  void SleepUntil(absl::Time when) override {
    sleeps.push_back(when);
    if (when > now_) now_ = when;
  }
  void Advance(absl::Duration d) { now_ += d; }
  std::vector<absl::Time> sleeps;

 private:
  absl::Time now_;
};

const absl::Time kStart = absl::FromUnixSeconds(1'000);

TEST(ReplayPacerTest, RealTimeIsDueAtTheRecordingsOffsetFromItsFirstSample) {
  FakeClock clock(kStart);
  absl::StatusOr<ReplayPacer> p = ReplayPacer::Create(1.0, 5'000'000'000, &clock);
  ASSERT_TRUE(p.ok());
  EXPECT_EQ(p->DueTime(5'000'000'000), kStart);
  EXPECT_EQ(p->DueTime(5'000'000'001), kStart + absl::Nanoseconds(1));
  EXPECT_EQ(p->DueTime(65'000'000'000), kStart + absl::Seconds(60));
}

TEST(ReplayPacerTest, SpeedNDividesTheOffsets) {
  FakeClock clock(kStart);
  absl::StatusOr<ReplayPacer> p = ReplayPacer::Create(4.0, 0, &clock);
  ASSERT_TRUE(p.ok());
  EXPECT_EQ(p->DueTime(1'000'000'000), kStart + absl::Milliseconds(250));
  EXPECT_EQ(p->DueTime(3), kStart + absl::Nanoseconds(1));  // 0.75 ns rounds to 1
  absl::StatusOr<ReplayPacer> slow = ReplayPacer::Create(0.5, 0, &clock);
  ASSERT_TRUE(slow.ok());
  EXPECT_EQ(slow->DueTime(1'000'000'000), kStart + absl::Seconds(2));
}

TEST(ReplayPacerTest, SpeedZeroIsAlwaysDueAndNeverSleeps) {
  FakeClock clock(kStart);
  absl::StatusOr<ReplayPacer> p = ReplayPacer::Create(0.0, 0, &clock);
  ASSERT_TRUE(p.ok());
  EXPECT_EQ(p->DueTime(100'000'000'000), absl::InfinitePast());
  EXPECT_EQ(p->WaitFor(100'000'000'000), absl::ZeroDuration());
  EXPECT_TRUE(clock.sleeps.empty());
}

TEST(ReplayPacerTest, WaitForSleepsUntilDueAndReportsLatenessWhenBehind) {
  FakeClock clock(kStart);
  absl::StatusOr<ReplayPacer> p = ReplayPacer::Create(1.0, 0, &clock);
  ASSERT_TRUE(p.ok());
  EXPECT_EQ(p->WaitFor(50'000'000), absl::ZeroDuration());  // 50 ms of samples
  ASSERT_EQ(clock.sleeps.size(), 1u);
  EXPECT_EQ(clock.sleeps[0], kStart + absl::Milliseconds(50));
  clock.Advance(absl::Milliseconds(200));  // the server held us back: now at 250 ms
  EXPECT_EQ(p->WaitFor(100'000'000), absl::Milliseconds(150));
  EXPECT_EQ(clock.sleeps.size(), 1u) << "a late batch goes at once";
  EXPECT_EQ(p->WaitFor(300'000'000), absl::ZeroDuration());  // the schedule did not slip
  EXPECT_EQ(clock.sleeps.back(), kStart + absl::Milliseconds(300));
}

TEST(ReplayPacerTest, NegativeOrNonFiniteSpeedIsInvalidArgument) {
  FakeClock clock(kStart);
  const absl::Status s = ReplayPacer::Create(-1.0, 0, &clock).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("speed: must be >= 0"), absl::string_view::npos) << s;
  EXPECT_EQ(ReplayPacer::Create(std::numeric_limits<double>::infinity(), 0, &clock).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ReplayPacer::Create(std::numeric_limits<double>::quiet_NaN(), 0, &clock).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace hotfire::client
