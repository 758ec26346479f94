// Backoff: the delays between a streamer's reconnection attempts, growing exponentially from
// `initial` by `multiplier` up to `max`, and the give-up rule: attempts stop once the stream has
// been down longer than `give_up_after` (measured from the first failure since the last
// successful attach, on the caller's clock, so tests need no sleeping).
//
// No jitter: a bench has one stream per session and a handful of benches per server, so there
// is no herd to spread; deterministic delays keep the client's log readable.
//
// Plain value type, not thread-safe.
#ifndef HOTFIRE_CLIENT_BACKOFF_H_
#define HOTFIRE_CLIENT_BACKOFF_H_

#include "absl/status/statusor.h"
#include "absl/time/time.h"

namespace hotfire::client {

struct BackoffOptions {
  absl::Duration initial = absl::Milliseconds(100);
  absl::Duration max = absl::Seconds(5);
  double multiplier = 2.0;
  // A firing lasts minutes: a stream down for longer than this is reported rather than retried.
  absl::Duration give_up_after = absl::Minutes(5);
};

class Backoff {
 public:
  // INVALID_ARGUMENT naming the field: initial > 0, max >= initial, multiplier >= 1,
  // give_up_after >= 0.
  static absl::StatusOr<Backoff> Create(const BackoffOptions& options);

  // A failure at `now`: the delay before the next attempt, or absl::InfiniteDuration() when the
  // stream has been down longer than give_up_after (stop retrying).
  absl::Duration NextDelay(absl::Time now);
  // A successful attach: the next failure starts from `initial` again.
  void Reset();

  int failures() const { return failures_; }  // since the last Reset

 private:
  explicit Backoff(const BackoffOptions& options) : options_(options) {}
  BackoffOptions options_;
  int failures_ = 0;
  absl::Duration next_ = absl::ZeroDuration();
  absl::Time first_failure_ = absl::InfinitePast();
};

}  // namespace hotfire::client

#endif  // HOTFIRE_CLIENT_BACKOFF_H_
