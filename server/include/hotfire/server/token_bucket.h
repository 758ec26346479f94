// TokenBucket: the sample-rate quota of a tenant (Hotfire's samples per second with a burst).
// Enforced by backpressure: the stream reactor asks how long to wait before reading on, never
// drops or refuses samples for it.
//
// Time is passed in (absl::Time), so the bucket is deterministic under test. Thread-safe.
#ifndef HOTFIRE_SERVER_TOKEN_BUCKET_H_
#define HOTFIRE_SERVER_TOKEN_BUCKET_H_

#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"

namespace hotfire::server {

class TokenBucket {
 public:
  // rate > 0 tokens per second; capacity = rate * burst_s (at least 1 token). Starts full.
  TokenBucket(double rate, double burst_s, absl::Time now);

  // Takes n tokens (a batch's samples). Always succeeds: the balance may go negative (a batch
  // larger than the burst is let through, and paid for afterwards). Returns how long the caller
  // must wait before the balance is back to >= 0: zero if it is not negative.
  absl::Duration Take(double n, absl::Time now);
  // The wait before the balance is >= 0, without taking.
  absl::Duration Wait(absl::Time now) const;
  // Changes the rate (tenants reloaded): the balance is kept, capped by the new capacity.
  void SetRate(double rate, double burst_s, absl::Time now);

  double rate() const;

 private:
  void Refill(absl::Time now) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  mutable absl::Mutex mu_;
  double rate_ ABSL_GUARDED_BY(mu_);
  double capacity_ ABSL_GUARDED_BY(mu_);
  double balance_ ABSL_GUARDED_BY(mu_);
  absl::Time last_ ABSL_GUARDED_BY(mu_);
};

}  // namespace hotfire::server

#endif  // HOTFIRE_SERVER_TOKEN_BUCKET_H_
