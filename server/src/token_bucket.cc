#include "hotfire/server/token_bucket.h"

#include <algorithm>

namespace hotfire::server {

namespace {
double CapacityFor(double rate, double burst_s) { return std::max(1.0, rate * burst_s); }
}  // namespace

TokenBucket::TokenBucket(double rate, double burst_s, absl::Time now)
    : rate_(rate), capacity_(CapacityFor(rate, burst_s)), balance_(capacity_), last_(now) {}

void TokenBucket::Refill(absl::Time now) {
  if (now <= last_) return;  // a clock that steps back never mints tokens
  balance_ = std::min(capacity_, balance_ + rate_ * absl::ToDoubleSeconds(now - last_));
  last_ = now;
}

absl::Duration TokenBucket::Take(double n, absl::Time now) {
  absl::MutexLock lock(&mu_);
  Refill(now);
  balance_ -= n;
  return balance_ >= 0 ? absl::ZeroDuration() : absl::Seconds(-balance_ / rate_);
}

absl::Duration TokenBucket::Wait(absl::Time now) const {
  absl::MutexLock lock(&mu_);
  double balance = balance_;
  if (now > last_) balance = std::min(capacity_, balance + rate_ * absl::ToDoubleSeconds(now - last_));
  return balance >= 0 ? absl::ZeroDuration() : absl::Seconds(-balance / rate_);
}

void TokenBucket::SetRate(double rate, double burst_s, absl::Time now) {
  absl::MutexLock lock(&mu_);
  Refill(now);
  rate_ = rate;
  capacity_ = CapacityFor(rate, burst_s);
  balance_ = std::min(balance_, capacity_);
}

double TokenBucket::rate() const {
  absl::MutexLock lock(&mu_);
  return rate_;
}

}  // namespace hotfire::server
