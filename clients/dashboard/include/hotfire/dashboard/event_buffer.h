// EventBuffer: the Server-Sent Events a dashboard watch has produced, numbered from 1, kept in a
// bounded ring so that a browser that reconnects with Last-Event-ID gets exactly the events it
// missed (none lost, none doubled), and one that reconnects too late is told so (`gap`) instead
// of being handed a stream with a silent hole.
//
// Bounds: at most `max_events` events and `max_bytes` bytes of payload (type + data); the oldest
// go first. An event larger than max_bytes is still kept alone (the newest event is never dropped).
//
// Thread-safe: one writer (the gRPC watch thread) and any number of readers (SSE connections).
#ifndef HOTFIRE_DASHBOARD_EVENT_BUFFER_H_
#define HOTFIRE_DASHBOARD_EVENT_BUFFER_H_

#include <cstddef>
#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"

namespace hotfire::dashboard {

struct SseEvent {
  uint64_t id = 0;
  std::string type;  // the SSE `event:` field
  std::string data;  // JSON, one line
};

class EventBuffer {
 public:
  EventBuffer(size_t max_events, size_t max_bytes);

  // Appends an event; returns its id (1, 2, ...).
  uint64_t Append(std::string type, std::string data);
  // No more events will come (the watch ended); readers waiting are woken.
  void Close();

  struct Read {
    std::vector<SseEvent> events;  // ids after the one asked for, in order, at most max_events
    // The reader asked to resume after an id whose successors are no longer held, or an id this
    // buffer never gave (another dashboard process): it must start over.
    bool gap = false;
    bool closed = false;  // Close() was called and every event after the one asked for is returned
  };
  // The events after `last_id` (0: from the start). Waits up to `wait` when there are none yet
  // and the buffer is open.
  Read ReadAfter(uint64_t last_id, size_t max_events, absl::Duration wait) const;

  uint64_t last_id() const;
  uint64_t oldest_id() const;  // 0 when empty
  size_t bytes() const;

 private:
  void TrimLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const size_t max_events_;
  const size_t max_bytes_;
  mutable absl::Mutex mu_;
  std::deque<SseEvent> events_ ABSL_GUARDED_BY(mu_);
  uint64_t next_id_ ABSL_GUARDED_BY(mu_) = 1;
  size_t bytes_ ABSL_GUARDED_BY(mu_) = 0;
  bool closed_ ABSL_GUARDED_BY(mu_) = false;
};

}  // namespace hotfire::dashboard

#endif  // HOTFIRE_DASHBOARD_EVENT_BUFFER_H_
