#include "hotfire/server/proto_time.h"

#include "absl/time/time.h"
#include "gtest/gtest.h"

namespace hotfire::server {
namespace {

TEST(ProtoTimeTest, KeepsSecondsAndNanosecondsOfAnInstantAfter1970) {
  // 2026-12-15T04:49:31.123456789Z = 1797310171 s after the epoch (computed by `date -u -d`).
  const absl::Time t = absl::FromUnixSeconds(1797310171) + absl::Nanoseconds(123456789);
  const google::protobuf::Timestamp proto = TimestampFromTime(t);
  EXPECT_EQ(proto.seconds(), 1797310171);
  EXPECT_EQ(proto.nanos(), 123456789);
}

TEST(ProtoTimeTest, NanosStayNonNegativeBefore1970) {
  // 0.25 s before the epoch is -1 s + 750 000 000 ns in Timestamp's convention.
  const google::protobuf::Timestamp proto = TimestampFromTime(absl::UnixEpoch() - absl::Milliseconds(250));
  EXPECT_EQ(proto.seconds(), -1);
  EXPECT_EQ(proto.nanos(), 750000000);
}

TEST(ProtoTimeTest, TruncatesBelowOneNanosecondTowardsThePast) {
  const absl::Time t = absl::FromUnixSeconds(10) + absl::Nanoseconds(5) + absl::Nanoseconds(1) / 4;
  const google::protobuf::Timestamp proto = TimestampFromTime(t);
  EXPECT_EQ(proto.seconds(), 10);
  EXPECT_EQ(proto.nanos(), 5);
}

TEST(ProtoTimeTest, TimeFromTimestampIsTheExactInverse) {
  google::protobuf::Timestamp before;
  before.set_seconds(-1);
  before.set_nanos(750000000);  // 0.25 s before the epoch
  EXPECT_EQ(TimeFromTimestamp(before), absl::UnixEpoch() - absl::Milliseconds(250));
  google::protobuf::Timestamp after;
  after.set_seconds(1797310171);
  after.set_nanos(123456789);
  const google::protobuf::Timestamp back = TimestampFromTime(TimeFromTimestamp(after));
  EXPECT_EQ(back.seconds(), 1797310171);
  EXPECT_EQ(back.nanos(), 123456789);
}

}  // namespace
}  // namespace hotfire::server
