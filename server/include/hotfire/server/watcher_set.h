// WatcherSet: the dashboards watching one session (WatchSession), each with its own decimation
// of the outputs, and the rules for a slow one.
//
// Every message goes through Send, which judges the watcher's queue after it: past
// SessionLimits::watch_queue_decimate queued messages the watcher's bucket doubles (its points
// per second halve: KIND_DECIMATED, at most once per batch, and no coarser than about one point
// per second of sample time); past watch_queue_drop it is dropped (KIND_DROPPED, then End with
// RESOURCE_EXHAUSTED) and hears nothing more. A dropped watcher stays in the set (so a loop over
// the set stays valid) until RemoveDropped.
//
// Sinks are called by the caller's thread, under the caller's lock (the session's): a WatchSink
// must not block. Not thread-safe.
#ifndef HOTFIRE_SERVER_WATCHER_SET_H_
#define HOTFIRE_SERVER_WATCHER_SET_H_

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "hotfire/detector_output.h"
#include "hotfire/server/session_limits.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::server {

class WatchSink;  // session.h

class WatcherSet {
 public:
  // `session_id` names the session in errors; `sample_rate_hz`: the run's nominal rate (points
  // per second from bucket lengths).
  WatcherSet(std::string session_id, const SessionLimits& limits, double sample_rate_hz, int detectors,
             int channels);
  ~WatcherSet();
  WatcherSet(const WatcherSet&) = delete;
  WatcherSet& operator=(const WatcherSet&) = delete;

  // A new watcher (ids 1, 2, ...), after checking the request: RESOURCE_EXHAUSTED past
  // max_watchers_per_session; INVALID_ARGUMENT for max_points_per_second outside
  // [0, max_watch_points_per_second] or a history_s that is negative or not finite. Sends nothing.
  absl::StatusOr<uint64_t> Add(const v1::WatchRequest& request, WatchSink* sink);
  void Remove(uint64_t id);
  void RemoveDropped();
  size_t size() const { return watchers_.size(); }
  bool empty() const { return watchers_.empty(); }

  // To one watcher (unknown or dropped: nothing), or to every watcher.
  void Send(uint64_t id, v1::WatchResponse response);
  void SendToAll(const v1::WatchResponse& response);

  // A batch starts: each watcher may be decimated once again.
  void BeginBatch();
  // One processed sample for every watcher's decimation, or for one (history).
  void AddSample(int64_t sequence, int64_t t_ns, std::span<const DetectorOutput> row, std::span<const double> inputs);
  void AddSampleTo(uint64_t id, int64_t sequence, int64_t t_ns, std::span<const DetectorOutput> row,
                   std::span<const double> inputs);
  // Sends each watcher's complete buckets (the session is at `next_sequence`), then `changes`
  // when it has any.
  void SendComplete(int64_t next_sequence, const v1::DetectorChanges* changes = nullptr);
  void SendCompleteTo(uint64_t id, int64_t next_sequence);

  // The run ended: each watcher gets its last (partial) bucket, `snapshot`, a SESSION_CLOSED
  // notice with `message`, and End(OK); the set is then empty.
  void CloseAll(const v1::Session& snapshot, const std::string& message);

 private:
  struct Watcher;
  Watcher* Find(uint64_t id);
  void SendTo(Watcher& w, v1::WatchResponse response);
  void SendDecimated(Watcher& w);

  const std::string session_id_;
  const size_t decimate_after_;
  const size_t drop_after_;
  const int32_t max_watchers_;
  const double max_points_per_second_;
  const int32_t max_buckets_per_message_;
  const double sample_rate_hz_;
  const int detectors_;
  const int channels_;
  std::vector<std::unique_ptr<Watcher>> watchers_;
  uint64_t next_id_ = 1;
};

}  // namespace hotfire::server

#endif  // HOTFIRE_SERVER_WATCHER_SET_H_
