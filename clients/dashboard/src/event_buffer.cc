#include "hotfire/dashboard/event_buffer.h"

#include <utility>

namespace hotfire::dashboard {

EventBuffer::EventBuffer(size_t max_events, size_t max_bytes)
    : max_events_(max_events < 1 ? 1 : max_events), max_bytes_(max_bytes) {}

uint64_t EventBuffer::Append(std::string type, std::string data) {
  absl::MutexLock lock(&mu_);
  SseEvent event{next_id_++, std::move(type), std::move(data)};
  bytes_ += event.type.size() + event.data.size();
  events_.push_back(std::move(event));
  TrimLocked();
  return events_.back().id;
}

void EventBuffer::TrimLocked() {
  while (events_.size() > 1 && (events_.size() > max_events_ || bytes_ > max_bytes_)) {
    bytes_ -= events_.front().type.size() + events_.front().data.size();
    events_.pop_front();
  }
}

void EventBuffer::Close() {
  absl::MutexLock lock(&mu_);
  closed_ = true;
}

EventBuffer::Read EventBuffer::ReadAfter(uint64_t last_id, size_t max_events, absl::Duration wait) const {
  absl::MutexLock lock(&mu_);
  const uint64_t last = next_id_ - 1;
  Read read;
  if (last_id > last) {  // never given by this buffer
    read.gap = true;
    return read;
  }
  auto ready = [this, last_id]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return closed_ || next_id_ - 1 > last_id; };
  mu_.AwaitWithTimeout(absl::Condition(&ready), wait);
  if (!events_.empty() && last_id + 1 < events_.front().id) {
    read.gap = true;
    return read;
  }
  for (const SseEvent& e : events_) {
    if (e.id <= last_id) continue;
    if (read.events.size() >= max_events) break;
    read.events.push_back(e);
  }
  const uint64_t through = read.events.empty() ? last_id : read.events.back().id;
  read.closed = closed_ && through == next_id_ - 1;
  return read;
}

uint64_t EventBuffer::last_id() const {
  absl::MutexLock lock(&mu_);
  return next_id_ - 1;
}

uint64_t EventBuffer::oldest_id() const {
  absl::MutexLock lock(&mu_);
  return events_.empty() ? 0 : events_.front().id;
}

size_t EventBuffer::bytes() const {
  absl::MutexLock lock(&mu_);
  return bytes_;
}

}  // namespace hotfire::dashboard
