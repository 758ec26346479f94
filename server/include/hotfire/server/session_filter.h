// SessionFilter: which sessions a ListSessions call asks for (bench, state, creation time
// range), read and checked once from the request, so that the live registry and the run
// archive (docs/archive.md) apply the same filter.
//
// A value type; thread-compatible.
#ifndef HOTFIRE_SERVER_SESSION_FILTER_H_
#define HOTFIRE_SERVER_SESSION_FILTER_H_

#include <string>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::server {

struct SessionFilter {
  absl::Time from = absl::InfinitePast();  // create_time >= from
  absl::Time to = absl::InfiniteFuture();  // create_time < to
  std::string bench;                       // empty: any
  v1::SessionState state = v1::SESSION_STATE_UNSPECIFIED;  // UNSPECIFIED: any

  // From ListSessionsRequest's bench, state, created_after and created_before. INVALID_ARGUMENT
  // naming the field for a timestamp outside google.protobuf.Timestamp's range (years 1 to
  // 9999, nanos in [0, 1e9)), a state that is not a SessionState, or a bench longer than
  // `max_string_length` (the longest bench a session can have).
  static absl::StatusOr<SessionFilter> FromRequest(const v1::ListSessionsRequest& request, int64_t max_string_length);

  bool Matches(const std::string& session_bench, absl::Time create_time, v1::SessionState session_state) const {
    return create_time >= from && create_time < to && (bench.empty() || bench == session_bench) &&
           (state == v1::SESSION_STATE_UNSPECIFIED || state == session_state);
  }
};

}  // namespace hotfire::server

#endif  // HOTFIRE_SERVER_SESSION_FILTER_H_
