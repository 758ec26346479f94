// The conversion between absl::Time (wall-clock instants inside the server) and the
// google.protobuf.Timestamp the API carries: UTC, nanosecond resolution, truncated towards the
// past (a Timestamp's nanos are always in [0, 1e9)).
//
// Free functions, thread-safe.
#ifndef HOTFIRE_SERVER_PROTO_TIME_H_
#define HOTFIRE_SERVER_PROTO_TIME_H_

#include "absl/time/time.h"
#include "google/protobuf/timestamp.pb.h"

namespace hotfire::server {

google::protobuf::Timestamp TimestampFromTime(absl::Time time);
// The inverse, exact: TimestampFromTime(TimeFromTimestamp(t)) == t for every valid Timestamp.
absl::Time TimeFromTimestamp(const google::protobuf::Timestamp& timestamp);

}  // namespace hotfire::server

#endif  // HOTFIRE_SERVER_PROTO_TIME_H_
