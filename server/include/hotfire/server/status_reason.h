// StatusReason: a machine-readable reason carried by an absl::Status, for the few failures a
// client must tell apart from others of the same code and act on differently. Inside the server
// it is a status payload; at the gRPC boundary (hotfire::service) it becomes the trailing
// metadata `hotfire-reason: <reason>`, which clients read back (hotfire::client::FromGrpc).
//
// The one reason so far: kSessionLost ("session-lost"), with ABORTED: the session named was
// issued by another server instance, or by this one before it restarted, and is gone with it.
// The run can go on only as a new session started from the beginning (docs/scaling.md).
//
// Why ABORTED, by gRPC's status code guide: UNAVAILABLE means "retry this same call", which every
// gRPC client, proxy and retry policy does, and no retry of the call can find the session; it
// also made the CLI report an unreachable server though the server had answered.
// FAILED_PRECONDITION means "do not retry until the system's state is fixed": nothing will fix
// it, and it is what a closed session answers. NOT_FOUND is an id this instance does not know or
// another tenant's, which must not be retried at any level. ABORTED is "retry at a higher level":
// start the sequence again (CreateSession for the run, stream from its first sample), which is
// exactly what `hotfire replay --max_restarts` does. ABORTED is also what a stream taken over by
// another client ends with; the reason tells the two apart, so a client checks IsSessionLost
// before treating an ABORTED as a take-over.
//
// Plain functions on values; thread-safe.
#ifndef HOTFIRE_SERVER_STATUS_REASON_H_
#define HOTFIRE_SERVER_STATUS_REASON_H_

#include <string>
#include <string_view>

#include "absl/status/status.h"

namespace hotfire::server {

// The payload's type URL inside the server, and the trailing metadata key on the wire.
inline constexpr char kReasonPayloadUrl[] = "type.hotfire.dev/hotfire.reason";
inline constexpr char kReasonTrailer[] = "hotfire-reason";
inline constexpr char kSessionLost[] = "session-lost";

// `status` with `reason` attached (an OK status stays OK, without a reason).
absl::Status WithReason(absl::Status status, std::string_view reason);
// The reason attached to `status`; empty when none.
std::string StatusReason(const absl::Status& status);
// ABORTED with `message` and the session-lost reason.
absl::Status SessionLostError(std::string_view message);
bool IsSessionLost(const absl::Status& status);

}  // namespace hotfire::server

#endif  // HOTFIRE_SERVER_STATUS_REASON_H_
