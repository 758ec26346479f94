// SampleStreamer: one session's StreamSamples stream, seen from the bench. The caller sends
// batches; the streamer numbers them, keeps each until an Acknowledgement covers it, and, when the
// stream breaks, reconnects by itself and re-sends what the server has not processed, so that
// the handler receives every output and event exactly once and no acknowledged-or-not batch is
// ever lost on the client's side.
//
// Protocol (proto/hotfire/v1/session_service.proto): the first message attaches with what the
// handler already has (DeliveryCursor: received_outputs_through, received_event_id); the server
// answers Attached{next_sequence}, re-sends the outputs and events the handler missed, then
// live traffic. The streamer then writes, in order, the held batches from next_sequence on
// (UnackedBatches trims a batch the server has processed in part) and the controls not yet
// answered, then new ones as they come.
//
// How a stream ends decides what happens next:
//   UNAVAILABLE (server down, connection reset, keepalive timeout), CANCELLED not asked for
//   here, INTERNAL, DEADLINE_EXCEEDED, or an OK end not asked for: reconnect after a capped
//   exponential backoff (Backoff), resume; give up after BackoffOptions::give_up_after down.
//   ABORTED: another client attached to the session and took it over. The streamer does not
//   fight it: it stops with ABORTED (the caller reports it). ABORTED with the session-lost
//   reason (IsSessionLost): the session died with its server instance; the streamer stops with
//   that status, reason kept, and the caller may start the run again as a new session.
//   OUT_OF_RANGE at attach (what the handler lacks is no longer in the server's replay
//   buffer), NOT_FOUND, FAILED_PRECONDITION (session closed), UNAUTHENTICATED,
//   PERMISSION_DENIED, INVALID_ARGUMENT: stop with that status.
// A BatchRejected with consumed = true drops that batch (its samples are lost and counted, the
// stream goes on); consumed = false means the server wants it again fixed, which the streamer
// cannot do: it stops with FAILED_PRECONDITION naming the batch and the reason. Send checks
// batches against the session's channels first so that this does not happen.
//
// Threads: the synchronous gRPC API with a worker thread that owns the stream's lifecycle and
// does every Write (attach, batches, controls, WritesDone), and a reader thread per stream
// connection that Reads and dispatches. The callback API would avoid the two threads, but a
// bench client has one stream, and its natural interface is a blocking Send (backpressure
// reaches the acquisition loop as a blocked call, not as a queue growing without end); blocking
// is what the synchronous API does, and reconnection is a plain loop instead of a state machine
// spread over reactions. gRPC allows one Write and one Read in flight at once on a stream,
// which is what the two threads do; Finish is called only after both are done.
//
// Backpressure: Send blocks while more than StreamerOptions::max_unacked_samples samples would
// be held (a batch larger than the bound is still sent, alone). The server's flow control
// blocks the worker's Write in turn when it stops reading.
//
// Thread-safe: Send, Arm, Acknowledge, Finish, Stop and the accessors may be called from any
// thread. The handler is called from the streamer's threads, never two calls at once, in the
// stream's order; it must not block for long and must not call Send or Finish (Arm and
// Acknowledge are fine: they only queue).
#ifndef HOTFIRE_CLIENT_SAMPLE_STREAMER_H_
#define HOTFIRE_CLIENT_SAMPLE_STREAMER_H_

#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <grpcpp/channel.h>
#include <grpcpp/client_context.h>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "hotfire/client/backoff.h"
#include "hotfire/client/connection.h"
#include "hotfire/client/delivery_cursor.h"
#include "hotfire/client/unacked_batches.h"
#include "hotfire/protocol/batch_shape.h"
#include "hotfire/v1/session_service.grpc.pb.h"

namespace hotfire::client {

// What the stream delivers. Default implementations ignore the message.
class StreamHandler {
 public:
  virtual ~StreamHandler() = default;
  // Each (re)attach, before what it replays.
  virtual void OnAttached(const v1::Attached& attached) { (void)attached; }
  // OUTPUT_MODE_EVERY_SAMPLE: each sample's outputs, once, in sequence order.
  virtual void OnOutputs(const v1::Outputs& outputs) { (void)outputs; }
  // OUTPUT_MODE_CHANGES: flag and state changes, once.
  virtual void OnChanges(const v1::DetectorChanges& changes) { (void)changes; }
  // Alarm events, once each, in id order.
  virtual void OnEvent(const v1::AlarmEvent& event) { (void)event; }
  virtual void OnAcknowledgement(const v1::Acknowledgement& ack) { (void)ack; }
  virtual void OnRejected(const v1::BatchRejected& rejected) { (void)rejected; }
  virtual void OnControlResult(const v1::ControlResult& result) { (void)result; }
  virtual void OnNotice(const v1::Notice& notice) { (void)notice; }
  // The stream broke with `why`; the streamer reconnects after `retry_in`.
  virtual void OnDisconnected(const absl::Status& why, absl::Duration retry_in) {
    (void)why;
    (void)retry_in;
  }
};

struct StreamerOptions {
  v1::OutputMode mode = v1::OUTPUT_MODE_EVERY_SAMPLE;
  std::string client = "hotfire-client/0.1";  // Attach.client, logged by the server
  int64_t max_unacked_samples = 20'000;        // Send blocks past this; >= 1
  int32_t max_batch_samples = 0;               // Send refuses larger batches; 0: not checked
  BackoffOptions backoff;
  // Finish: how long to wait for the server to end the stream after the last acknowledgement.
  absl::Duration finish_timeout = absl::Seconds(30);
  // What the handler already has from an earlier stream (a client restarted mid-run); none by
  // default, so the server replays everything the session has produced.
  int64_t received_outputs_through = -1;
  uint64_t received_event_id = 0;
};

struct StreamerStats {
  int64_t attaches = 0;            // successful attaches, the first included
  int64_t reconnects = 0;          // failures followed by a retry
  int64_t batches_written = 0;     // Writes of batches, re-sends included
  int64_t batches_resent = 0;      // of those, after a reconnect
  int64_t processed_through = -1;  // highest sequence the server acknowledged
  int64_t samples_rejected = 0;    // consumed by rejections (lost)
  int64_t unacked_samples = 0;     // held now
  int64_t duplicate_samples_dropped = 0;  // outputs the server sent twice (DeliveryCursor)
  int64_t duplicate_events_dropped = 0;
};

class SampleStreamer {
 public:
  // Attaches to `session_id` (retrying as after a break while the server is unavailable) and
  // returns once Attached has arrived; the status that stopped it otherwise. INVALID_ARGUMENT
  // for bad options, naming the field. `handler` must outlive the streamer.
  static absl::StatusOr<std::unique_ptr<SampleStreamer>> Start(std::shared_ptr<grpc::Channel> channel,
                                                               ConnectionOptions connection,
                                                               std::string session_id, StreamHandler* handler,
                                                               StreamerOptions options);
  ~SampleStreamer();  // Stop()s if Finish was not called
  SampleStreamer(const SampleStreamer&) = delete;
  SampleStreamer& operator=(const SampleStreamer&) = delete;

  // Queues a batch (t_ns and one column per channel of the session, each as long as t_ns) and
  // returns the sequence number given to its first sample. Blocks while the unacknowledged
  // samples would exceed the bound. INVALID_ARGUMENT for a batch the server would reject without
  // consuming it (empty, ragged, a channel unknown, missing or twice, too large), naming what;
  // after the streamer stopped: the status it stopped with (FAILED_PRECONDITION after Finish).
  absl::StatusOr<int64_t> Send(v1::SampleBatch batch);

  // Controls, written after the batches queued before them; answered through
  // StreamHandler::OnControlResult. A control unanswered when the stream broke is sent again
  // after the reconnect (arming twice is the same arming; a second acknowledgement is answered
  // ok = false). INVALID_ARGUMENT for an empty `by`.
  absl::Status Arm(std::string detector, bool armed);
  absl::Status Acknowledge(uint64_t event_id, std::string by, std::string note = "");

  // Waits until every batch is acknowledged and every control answered (through reconnects),
  // closes the write side and waits for the server to end the stream. OK, or why it stopped
  // (any batch still held then was not processed). Idempotent.
  absl::Status Finish();
  // Cancels the stream now; held batches are dropped. Idempotent.
  void Stop();

  // The latest Attached (the first one's session tells the channels and detectors).
  v1::Attached attached() const;
  StreamerStats stats() const;
  // Sequence number the next Send assigns.
  int64_t next_sequence() const;

 private:
  struct Control {
    v1::StreamRequest request;
    int64_t position = 0;  // written once the batches before this sequence number are
    bool written = false;  // on the current stream
  };
  using Stream = grpc::ClientReaderWriter<v1::StreamRequest, v1::StreamResponse>;

  SampleStreamer(std::shared_ptr<grpc::Channel> channel, ConnectionOptions connection, std::string session_id,
                 StreamHandler* handler, StreamerOptions options, Backoff backoff);

  void Run();                                        // worker thread
  absl::Status RunStream();                          // one stream, attach to end
  void WriteLoop(Stream* stream, grpc::ClientContext* context);
  void ReadLoop(Stream* stream, grpc::ClientContext* context);  // reader thread
  void Dispatch(v1::StreamResponse* response, grpc::ClientContext* context);
  absl::Status QueueControl(v1::StreamRequest request);
  absl::Status CheckBatch(const v1::SampleBatch& batch) const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  bool WriterCanProceed() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  bool AllDone() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void Join();

  const std::shared_ptr<grpc::Channel> channel_;
  const ConnectionOptions connection_;
  const std::string session_id_;
  StreamHandler* const handler_;
  const StreamerOptions options_;
  const std::unique_ptr<v1::SessionService::Stub> stub_;

  mutable absl::Mutex mu_;
  Backoff backoff_ ABSL_GUARDED_BY(mu_);
  UnackedBatches unacked_ ABSL_GUARDED_BY(mu_);
  DeliveryCursor cursor_ ABSL_GUARDED_BY(mu_);
  std::deque<Control> controls_ ABSL_GUARDED_BY(mu_);  // unanswered, in order
  // The session's batch rules (its channels, from the first Attached; max_batch_samples).
  std::optional<protocol::BatchShape> shape_ ABSL_GUARDED_BY(mu_);
  v1::Attached attached_ ABSL_GUARDED_BY(mu_);
  bool ever_attached_ ABSL_GUARDED_BY(mu_) = false;
  int64_t write_cursor_ ABSL_GUARDED_BY(mu_) = 0;     // next sequence to write on this stream
  int64_t resend_until_ ABSL_GUARDED_BY(mu_) = 0;     // writes below this are re-sends
  grpc::ClientContext* context_ ABSL_GUARDED_BY(mu_) = nullptr;  // of the current stream
  bool broken_ ABSL_GUARDED_BY(mu_) = false;          // the current stream's reads ended
  bool session_closed_ ABSL_GUARDED_BY(mu_) = false;  // Notice SESSION_CLOSED seen
  // A batch came back REASON_NOT_DURABLE (the server's --data_dir refused it): the stream is
  // ended and resumed after a backoff, which sends it again.
  bool not_durable_ ABSL_GUARDED_BY(mu_) = false;
  std::string session_closed_message_ ABSL_GUARDED_BY(mu_);
  bool finish_requested_ ABSL_GUARDED_BY(mu_) = false;
  bool writes_done_ ABSL_GUARDED_BY(mu_) = false;     // WritesDone sent after everything was acked
  bool stop_requested_ ABSL_GUARDED_BY(mu_) = false;
  bool stopped_ ABSL_GUARDED_BY(mu_) = false;         // the worker has ended
  absl::Status fatal_ ABSL_GUARDED_BY(mu_);            // a reason to stop found while streaming
  absl::Status terminal_ ABSL_GUARDED_BY(mu_);         // what the worker ended with
  StreamerStats stats_ ABSL_GUARDED_BY(mu_);

  absl::Mutex join_mu_;
  std::thread worker_ ABSL_GUARDED_BY(join_mu_);
};

}  // namespace hotfire::client

#endif  // HOTFIRE_CLIENT_SAMPLE_STREAMER_H_
