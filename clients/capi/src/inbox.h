// Inbox: what a C API session's stream delivers, held for the caller to poll. The stream's
// handler (SampleStreamer's threads) appends each sample's outputs and each alarm event; the
// caller's read calls copy them out, oldest first, waiting up to a timeout for the first.
//
// Bounds: the outputs are bounded by the sender (CapiSession::Send refuses a batch whose outputs
// could take the unread ones past the limit), so appending never blocks the stream's reader and
// never drops an output. Events cannot be bounded that way (a close or an operator's
// acknowledgement adds some); past max_events the oldest unread one is dropped and counted.
//
// Thread-safe: the handler callbacks and the reads may run on different threads.
#ifndef HOTFIRE_CLIENTS_CAPI_INBOX_H_
#define HOTFIRE_CLIENTS_CAPI_INBOX_H_

#include <cstdint>
#include <deque>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "hotfire/client/sample_streamer.h"
#include "hotfire/hotfire_c.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::capi {

// hotfire_event from the protocol's message (names cut to fit, NUL-terminated).
hotfire_event ToCEvent(const v1::AlarmEvent& event);

class Inbox final : public client::StreamHandler {
 public:
  Inbox(int detectors, int64_t max_events) : detectors_(detectors), max_events_(max_events) {}

  void OnOutputs(const v1::Outputs& outputs) override;
  void OnEvent(const v1::AlarmEvent& event) override;
  void OnAttached(const v1::Attached& attached) override;

  // Events not from the stream (those a close produced), appended in order.
  void AddEvents(const std::vector<v1::AlarmEvent>& events);

  struct Read {
    int64_t count = 0;
    int64_t first_sequence = -1;
  };
  // Copies up to max_samples samples (t_ns[i], outputs[i * detectors + d]); waits up to
  // `timeout` for one. INTERNAL if the server sent outputs this client cannot read (then
  // nothing more is delivered).
  absl::Status ReadOutputs(int64_t* t_ns, hotfire_output* outputs, int64_t max_samples, absl::Duration timeout,
                           Read* read);
  absl::Status ReadEvents(hotfire_event* events, int64_t capacity, absl::Duration timeout, int64_t* count);

  int64_t unread_samples() const;
  int64_t received_through() const;  // sequence of the last sample's outputs received, -1 none
  uint64_t last_event_id() const;
  int64_t events_dropped() const;
  int64_t events_received() const;
  int64_t attaches() const;

 private:
  void PushEventLocked(const v1::AlarmEvent& event) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const int detectors_;
  const int64_t max_events_;
  mutable absl::Mutex mu_;
  std::deque<int64_t> t_ns_ ABSL_GUARDED_BY(mu_);
  std::deque<int64_t> sequence_ ABSL_GUARDED_BY(mu_);
  std::deque<hotfire_output> outputs_ ABSL_GUARDED_BY(mu_);  // detectors_ per sample
  std::deque<hotfire_event> events_ ABSL_GUARDED_BY(mu_);
  int64_t received_through_ ABSL_GUARDED_BY(mu_) = -1;
  uint64_t last_event_id_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t events_dropped_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t events_received_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t attaches_ ABSL_GUARDED_BY(mu_) = 0;
  absl::Status error_ ABSL_GUARDED_BY(mu_);
};

}  // namespace hotfire::capi

#endif  // HOTFIRE_CLIENTS_CAPI_INBOX_H_
