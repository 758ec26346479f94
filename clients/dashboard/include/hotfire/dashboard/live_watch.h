// LiveWatch: one hotfired WatchSession followed for one browser login, turned into SSE events
// (watch_json.h) in an EventBuffer that outlives the browser's connections, so a page that
// reconnects resumes with Last-Event-ID. The watch runs on its own thread with the browser's
// token; when hotfired ends it, an "end" event carries the status and the buffer closes.
//
// Thread-safe. The destructor cancels the watch and joins its thread.
#ifndef HOTFIRE_DASHBOARD_LIVE_WATCH_H_
#define HOTFIRE_DASHBOARD_LIVE_WATCH_H_

#include <atomic>
#include <cstddef>
#include <memory>
#include <string>
#include <thread>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "hotfire/client/session_client.h"
#include "hotfire/dashboard/event_buffer.h"

namespace hotfire::dashboard {

struct LiveWatchOptions {
  double max_points_per_second = 50;  // WatchRequest.max_points_per_second
  double history_s = 3600;           // WatchRequest.history_s: the run so far, as far as hotfired holds it
  size_t max_events = 100'000;        // EventBuffer bounds
  size_t max_bytes = 16 << 20;
};

class LiveWatch {
 public:
  LiveWatch(client::SessionClient client, int backend, std::string session_id, const LiveWatchOptions& options);
  ~LiveWatch();
  LiveWatch(const LiveWatch&) = delete;
  LiveWatch& operator=(const LiveWatch&) = delete;

  const EventBuffer& buffer() const { return buffer_; }
  // The latest "session" event's data ("" before the first), resent after a gap.
  std::string latest_session_json() const;
  bool ended() const { return ended_.load(); }

  // Readers (SSE connections) in, out; an idle watch (no reader for a while) is stopped by its owner.
  void AddReader(absl::Time now);
  void RemoveReader(absl::Time now);
  int readers() const;
  absl::Time last_reader_time() const;

 private:
  void Run(client::SessionClient client);

  const int backend_;
  const std::string session_id_;
  const LiveWatchOptions options_;
  EventBuffer buffer_;
  client::WatchCanceller canceller_;
  std::atomic<bool> ended_{false};
  mutable absl::Mutex mu_;
  std::string latest_session_ ABSL_GUARDED_BY(mu_);
  int readers_ ABSL_GUARDED_BY(mu_) = 0;
  absl::Time last_reader_ ABSL_GUARDED_BY(mu_);
  std::thread thread_;  // last: starts after everything above is built
};

}  // namespace hotfire::dashboard

#endif  // HOTFIRE_DASHBOARD_LIVE_WATCH_H_
