#include "hotfire/service/delayed_calls.h"

#include "absl/time/clock.h"

namespace hotfire::service {

DelayedCalls::DelayedCalls() : thread_([this] { Loop(); }) {}

DelayedCalls::~DelayedCalls() {
  {
    absl::MutexLock lock(&mu_);
    stop_ = true;
  }
  thread_.join();
}

void DelayedCalls::RunAt(absl::Time when, std::function<void()> fn) {
  absl::MutexLock lock(&mu_);
  due_.emplace(when, std::move(fn));
}

void DelayedCalls::Loop() {
  absl::MutexLock lock(&mu_);
  while (!stop_) {
    const absl::Time now = absl::Now();
    if (!due_.empty() && due_.begin()->first <= now) {
      std::function<void()> fn = std::move(due_.begin()->second);
      due_.erase(due_.begin());
      mu_.Unlock();
      fn();
      mu_.Lock();
      continue;
    }
    const absl::Time wake = due_.empty() ? now + absl::Milliseconds(100) : due_.begin()->first;
    // Wakes on a new earlier call (the map's head changes) or on stop.
    const absl::Time head = due_.empty() ? absl::InfiniteFuture() : due_.begin()->first;
    auto changed = [this, head]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
      return stop_ || (!due_.empty() && due_.begin()->first < head);
    };
    mu_.AwaitWithDeadline(absl::Condition(&changed), wake);
  }
}

}  // namespace hotfire::service
