// StatusReason: a machine-readable reason carried by an absl::Status, for the few failures a
// client must tell apart from others of the same code and act on differently. Inside a process
// (the server's session logic, the client's calls) it is a payload of the absl::Status; on the
// wire it is the trailing metadata `hotfire-reason: <reason>` (kReasonTrailer), which the
// server's gRPC boundary writes (hotfire::service::ToGrpc) and the client reads back
// (hotfire::client::FromGrpc, through ParseReasonTrailer).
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
// The Python client (clients/python/hotfire_client/errors.py) spells the same two strings.
//
// Plain functions on values; thread-safe.
#ifndef HOTFIRE_PROTOCOL_STATUS_REASON_H_
#define HOTFIRE_PROTOCOL_STATUS_REASON_H_

#include <cstddef>
#include <string>
#include <string_view>

#include "absl/status/status.h"

namespace hotfire::protocol {

// The trailing metadata key that carries a status's reason.
inline constexpr char kReasonTrailer[] = "hotfire-reason";
// The reason of a session lost with its server instance (with ABORTED).
inline constexpr char kSessionLost[] = "session-lost";
// A reason is 1 to kMaxReasonLength characters of [a-z0-9-]: a short word, never free text.
inline constexpr size_t kMaxReasonLength = 64;

// `status` with `reason` attached (an OK status stays OK, without a reason). Every payload and
// the message are kept.
absl::Status WithReason(absl::Status status, std::string_view reason);
// The reason attached to `status`; empty when none.
std::string StatusReason(const absl::Status& status);
// ABORTED with `message` and the session-lost reason.
absl::Status SessionLostError(std::string_view message);
// ABORTED with the session-lost reason: both, since a take-over is ABORTED without it.
bool IsSessionLost(const absl::Status& status);

// The reason in a received `hotfire-reason` trailer value: the value itself when it is a reason
// (see kMaxReasonLength), else empty. A peer's trailer is the peer's bytes: a value that is no
// reason (too long, upper case, spaces, control bytes) names none rather than a truncated one.
std::string_view ParseReasonTrailer(std::string_view value);

}  // namespace hotfire::protocol

#endif  // HOTFIRE_PROTOCOL_STATUS_REASON_H_
