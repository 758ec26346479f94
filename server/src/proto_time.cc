#include "hotfire/server/proto_time.h"

#include <cstdint>

namespace hotfire::server {

google::protobuf::Timestamp TimestampFromTime(absl::Time time) {
  google::protobuf::Timestamp proto;
  // ToUnixSeconds rounds towards the past, so the remainder is in [0, 1 s) before and after 1970.
  const int64_t seconds = absl::ToUnixSeconds(time);
  proto.set_seconds(seconds);
  proto.set_nanos(static_cast<int32_t>((time - absl::FromUnixSeconds(seconds)) / absl::Nanoseconds(1)));
  return proto;
}

absl::Time TimeFromTimestamp(const google::protobuf::Timestamp& timestamp) {
  return absl::FromUnixSeconds(timestamp.seconds()) + absl::Nanoseconds(timestamp.nanos());
}

}  // namespace hotfire::server
