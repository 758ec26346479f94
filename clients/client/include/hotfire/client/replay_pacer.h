// ReplayPacer: when a replay sends each batch. At speed s > 0 the sample at recording time t is
// due at start + (t - t_first) / s on the wall clock (s = 1: real time as recorded; s = 10: ten
// times faster); at speed 0 everything is due at once (as fast as the server takes it, which
// backpressure then paces). A batch is due when its last sample is: a live bench cannot send a
// sample before it was acquired.
//
// The clock is injected (Clock), so the arithmetic is tested without sleeping. A replay that
// falls behind (a slow server) sends what is overdue at once and does not slow the schedule.
//
// ReplayPacer is a value type, not thread-safe; SystemClock is thread-safe.
#ifndef HOTFIRE_CLIENT_REPLAY_PACER_H_
#define HOTFIRE_CLIENT_REPLAY_PACER_H_

#include <cstdint>

#include "absl/status/statusor.h"
#include "absl/time/time.h"

namespace hotfire::client {

class Clock {
 public:
  virtual ~Clock() = default;
  virtual absl::Time Now() = 0;
  virtual void SleepUntil(absl::Time when) = 0;
};

class SystemClock final : public Clock {
 public:
  absl::Time Now() override { return absl::Now(); }
  void SleepUntil(absl::Time when) override;
};

class ReplayPacer {
 public:
  // INVALID_ARGUMENT for a speed that is negative or not finite ("speed: must be >= 0, got -1").
  // `t_first_ns`: the recording's first sample time; the schedule starts at clock->Now().
  static absl::StatusOr<ReplayPacer> Create(double speed, int64_t t_first_ns, Clock* clock);

  // Wall time at which the sample at `t_ns` is due (InfinitePast at speed 0).
  absl::Time DueTime(int64_t t_ns) const;
  // Sleeps until DueTime(t_ns) (not at all if it has passed). Returns how late it was (>= 0).
  absl::Duration WaitFor(int64_t t_ns);

  double speed() const { return speed_; }
  absl::Time start() const { return start_; }

 private:
  ReplayPacer(double speed, int64_t t_first_ns, Clock* clock, absl::Time start)
      : speed_(speed), t_first_ns_(t_first_ns), clock_(clock), start_(start) {}
  double speed_;
  int64_t t_first_ns_;
  Clock* clock_;
  absl::Time start_;
};

}  // namespace hotfire::client

#endif  // HOTFIRE_CLIENT_REPLAY_PACER_H_
