#include "hotfire/server/token_bucket.h"

#include "absl/time/time.h"
#include "gtest/gtest.h"

namespace hotfire::server {
namespace {

const absl::Time kT0 = absl::FromUnixSeconds(1'000'000);

TEST(TokenBucketTest, StartsFullAndLetsTheBurstThroughWithoutWaiting) {
  TokenBucket bucket(1000, 0.5, kT0);  // capacity 500
  EXPECT_EQ(bucket.Take(500, kT0), absl::ZeroDuration());
  EXPECT_EQ(bucket.Wait(kT0), absl::ZeroDuration());
}

TEST(TokenBucketTest, ADebtIsPaidAtTheRate) {
  TokenBucket bucket(1000, 0.5, kT0);
  // 500 in the bucket, 800 taken: 300 owed at 1000/s is 0.3 s.
  EXPECT_EQ(bucket.Take(800, kT0), absl::Milliseconds(300));
  EXPECT_EQ(bucket.Wait(kT0 + absl::Milliseconds(100)), absl::Milliseconds(200));
  EXPECT_EQ(bucket.Wait(kT0 + absl::Milliseconds(300)), absl::ZeroDuration());
}

TEST(TokenBucketTest, RefillStopsAtCapacity) {
  TokenBucket bucket(100, 1.0, kT0);  // capacity 100
  bucket.Take(100, kT0);
  // An hour idle refills to 100, not to 360 000: 150 taken leaves 50 owed (0.5 s).
  EXPECT_EQ(bucket.Take(150, kT0 + absl::Hours(1)), absl::Milliseconds(500));
}

TEST(TokenBucketTest, SustainedRateAtExactlyTheQuotaNeverWaits) {
  TokenBucket bucket(1000, 0.05, kT0);  // capacity 50 = one 50-sample batch
  absl::Time now = kT0;
  for (int i = 0; i < 1000; ++i) {
    ASSERT_EQ(bucket.Take(50, now), absl::ZeroDuration()) << "batch " << i;
    now += absl::Milliseconds(50);
  }
}

TEST(TokenBucketTest, AClockSteppingBackMintsNothing) {
  TokenBucket bucket(1000, 1.0, kT0);
  bucket.Take(1000, kT0);
  EXPECT_EQ(bucket.Take(100, kT0 - absl::Seconds(10)), absl::Milliseconds(100));
}

TEST(TokenBucketTest, SetRateKeepsTheBalanceCappedByTheNewCapacity) {
  TokenBucket bucket(1000, 1.0, kT0);  // 1000 in the bucket
  bucket.SetRate(100, 1.0, kT0);       // capacity 100: balance 100
  EXPECT_EQ(bucket.Take(200, kT0), absl::Seconds(1));
  EXPECT_DOUBLE_EQ(bucket.rate(), 100);
}

TEST(TokenBucketTest, CapacityIsAtLeastOneToken) {
  TokenBucket bucket(10, 0.0, kT0);  // rate * burst = 0: capacity 1
  EXPECT_EQ(bucket.Take(1, kT0), absl::ZeroDuration());
  EXPECT_EQ(bucket.Take(1, kT0), absl::Milliseconds(100));
}

}  // namespace
}  // namespace hotfire::server
