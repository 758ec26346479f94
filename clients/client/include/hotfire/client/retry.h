// RetryIdempotent: one unary call that is safe to repeat (GetServerInfo; CreateSession, which is
// idempotent on its run_id; CloseSession, which returns the same summary when repeated; the
// reads), retried while the server cannot be reached: a restart of hotfired (with --data_dir its
// sessions come back), a cut connection, a proxy failing over. The delays are the streamer's
// Backoff (100 ms doubling to 5 s by default), cut short as soon as the channel is connected
// again, and the retries stop once the call has failed for longer than give_up_after.
//
// Transient: UNAVAILABLE and DEADLINE_EXCEEDED (session-lost is ABORTED, which no retry mends).
// Any other status, and the last transient one when giving up, is returned as it is.
//
// Blocking (it sleeps between attempts); thread-compatible.
#ifndef HOTFIRE_CLIENT_RETRY_H_
#define HOTFIRE_CLIENT_RETRY_H_

#include <algorithm>
#include <functional>
#include <memory>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "grpcpp/grpcpp.h"
#include "hotfire/client/backoff.h"
#include "hotfire/client/connection.h"

namespace hotfire::client {

inline bool IsTransient(const absl::Status& status) {
  if (IsSessionLost(status)) return false;
  return status.code() == absl::StatusCode::kUnavailable || status.code() == absl::StatusCode::kDeadlineExceeded;
}

// `call` is the attempt; `on_retry(status, delay)`, if given, hears of each failure that is
// retried (for the user's log). `channel` is the call's channel, watched for reconnection.
template <typename T>
absl::StatusOr<T> RetryIdempotent(const std::shared_ptr<grpc::Channel>& channel, const BackoffOptions& options,
                                  const std::function<absl::StatusOr<T>()>& call,
                                  const std::function<void(const absl::Status&, absl::Duration)>& on_retry = {}) {
  absl::StatusOr<Backoff> backoff = Backoff::Create(options);
  if (!backoff.ok()) return backoff.status();
  for (;;) {
    absl::StatusOr<T> result = call();
    if (result.ok() || !IsTransient(result.status())) return result;
    const absl::Duration delay = backoff->NextDelay(absl::Now());
    if (delay == absl::InfiniteDuration()) return result;
    if (on_retry) on_retry(result.status(), delay);
    const absl::Time until = absl::Now() + delay;
    // Go at once when the server is back rather than waiting the whole delay.
    while (absl::Now() < until) {
      if (channel->WaitForConnected(absl::ToChronoTime(std::min(until, absl::Now() + absl::Milliseconds(100))))) break;
    }
  }
}

}  // namespace hotfire::client

#endif  // HOTFIRE_CLIENT_RETRY_H_
