#include "hotfire/server/session_filter.h"

#include <cstdint>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "hotfire/server/proto_time.h"

namespace hotfire::server {
namespace {

// google.protobuf.Timestamp's documented range: 0001-01-01T00:00:00Z to 9999-12-31T23:59:59Z.
constexpr int64_t kMinSeconds = -62'135'596'800;
constexpr int64_t kMaxSeconds = 253'402'300'799;

absl::StatusOr<absl::Time> Bound(bool has, const google::protobuf::Timestamp& t, const char* field,
                                 absl::Time unset) {
  if (!has) return unset;
  if (t.seconds() < kMinSeconds || t.seconds() > kMaxSeconds || t.nanos() < 0 || t.nanos() >= 1'000'000'000) {
    return absl::InvalidArgumentError(absl::StrCat(field, ": not a valid timestamp (seconds ", t.seconds(), ", nanos ",
                                                   t.nanos(), "; years 1 to 9999, nanos in [0, 1e9))"));
  }
  return TimeFromTimestamp(t);
}

}  // namespace

absl::StatusOr<SessionFilter> SessionFilter::FromRequest(const v1::ListSessionsRequest& request,
                                                         int64_t max_string_length) {
  SessionFilter filter;
  absl::StatusOr<absl::Time> from =
      Bound(request.has_created_after(), request.created_after(), "created_after", absl::InfinitePast());
  if (!from.ok()) return from.status();
  absl::StatusOr<absl::Time> to =
      Bound(request.has_created_before(), request.created_before(), "created_before", absl::InfiniteFuture());
  if (!to.ok()) return to.status();
  if (!v1::SessionState_IsValid(request.state())) {
    return absl::InvalidArgumentError(absl::StrCat("state: ", static_cast<int>(request.state()),
                                                   " is not a SessionState"));
  }
  if (static_cast<int64_t>(request.bench().size()) > max_string_length) {
    return absl::InvalidArgumentError(absl::StrCat("bench: ", request.bench().size(),
                                                   " characters exceeds the limit of ", max_string_length,
                                                   " (max_string_length)"));
  }
  filter.from = *from;
  filter.to = *to;
  filter.bench = request.bench();
  filter.state = request.state();
  return filter;
}

}  // namespace hotfire::server
