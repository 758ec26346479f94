// Clock: the time, and the waits, of hotfired's session lifecycle (session_lifecycle.h): the
// sweep's period and the drain's deadline. SystemClock is the real one; tests drive a fake one,
// so that what happens at which time is decided by the test, not by the machine's speed.
//
// Thread-safety: SystemClock is thread-safe; a fake is whatever its test needs.
#ifndef HOTFIRE_SERVER_CLOCK_H_
#define HOTFIRE_SERVER_CLOCK_H_

#include "absl/synchronization/notification.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"

namespace hotfire::server {

class Clock {
 public:
  virtual ~Clock() = default;
  virtual absl::Time Now() = 0;
  // Waits until `deadline` or until `wake` is notified, whichever comes first. True when `wake`
  // was notified (also when it already was on entry).
  virtual bool WaitUntil(absl::Time deadline, absl::Notification& wake) = 0;
};

class SystemClock final : public Clock {
 public:
  absl::Time Now() override { return absl::Now(); }
  bool WaitUntil(absl::Time deadline, absl::Notification& wake) override {
    return wake.WaitForNotificationWithDeadline(deadline);
  }
};

}  // namespace hotfire::server

#endif  // HOTFIRE_SERVER_CLOCK_H_
