// SampleStreamReactor: one bench stream (StreamSamples) on gRPC's callback API.
//
// Reads requests one at a time and hands them to the attached Session, which answers through
// this reactor as its StreamSink. One write in flight; the queue of responses is bounded by
// ServiceOptions::max_stream_queue: at the bound the reactor stops reading, so gRPC's flow
// control pushes back to the bench instead of the server buffering without end or dropping
// outputs. The tenant's sample-rate quota delays the next read with a timer (DelayedCalls):
// backpressure again, never a refusal.
//
// Frames arrive as raw bytes and are parsed here, so that one that is not a StreamRequest ends
// the stream with INVALID_ARGUMENT naming it (gRPC's typed reader would report it as the end of
// the client's stream, and the stream would end OK with the bench's later batches unread).
//
// A batch is stepped a bounded slice at a time (Session::StartBatch, SessionLimits::
// slice_detector_steps): the reaction steps the first slice, the service's slice threads
// (HotfireService::slice_work) the others, one slice per turn so that streams take turns; the
// next read starts once the batch is done, so order, backpressure and the one acknowledgement
// per batch are as for a batch stepped whole.
//
// Nothing blocks inside a reaction. Lock order: session, then this reactor's mutex; the reactor
// never calls into the session with its mutex held, and never in OnWriteDone.
// Owned by gRPC: deletes itself in OnDone.
#ifndef HOTFIRE_SERVICE_SAMPLE_STREAM_REACTOR_H_
#define HOTFIRE_SERVICE_SAMPLE_STREAM_REACTOR_H_

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "grpcpp/grpcpp.h"
#include "hotfire/server/session.h"
#include "hotfire/server/token_bucket.h"
#include "hotfire/service/hotfire_service.h"
#include "hotfire/service/write_queue.h"

namespace hotfire::service {

class SampleStreamReactor final : public grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer>,
                                  public server::StreamSink {
 public:
  SampleStreamReactor(HotfireService* service, grpc::CallbackServerContext* context);

  // server::StreamSink (called by the session with its mutex held).
  void Send(v1::StreamResponse response) override;
  void End(absl::Status status) override;

  void OnReadDone(bool ok) override;
  void OnWriteDone(bool ok) override;
  void OnCancel() override;
  void OnDone() override;

 private:
  ~SampleStreamReactor() override;
  // Handles request_ (a batch is moved out of it); returns the tokens' wait before the next read
  // (batches only).
  absl::Duration Handle(v1::StreamRequest& request);
  void HandleAttach(const v1::Attach& attach);
  // Ends the stream with `status` once the queue is written (ABORTED: the queue is dropped, its
  // messages are in the session's replay buffer for the next attach).
  void RequestFinish(const grpc::Status& status, bool drop_queue);
  // After a read is handled or a write completes: read on, pause, or wait for the quota.
  void ScheduleNextRead(absl::Duration wait);
  void LogResponse(const v1::StreamResponse& response);
  // Serialises `message` (the queue's in-flight one) into write_buffer_ and starts its write.
  void StartWriteOf(const v1::StreamResponse& message);
  // Events of the replay that follows Attached, not to be logged again. Send (hence LogResponse)
  // is called by the session under its lock, one call at a time.
  int32_t replayed_events_to_skip_ = 0;

  HotfireService* const service_;
  grpc::CallbackServerContext* const context_;
  std::optional<HotfireService::CallInfo> call_;  // set once authorized (constructor)
  std::shared_ptr<server::Session> session_;      // set by the attach (reaction thread only)
  std::shared_ptr<server::TokenBucket> bucket_;
  uint64_t attachment_ = 0;
  grpc::ByteBuffer read_buffer_;  // the frame being read (reaction thread only)
  v1::StreamRequest request_;     // read_buffer_ parsed
  int64_t frames_read_ = 0;       // for the error naming a bad frame
  // The in-flight write's bytes: one write at a time (WriteQueue), so one writer at a time.
  grpc::ByteBuffer write_buffer_;
  absl::Time last_throttle_notice_ = absl::InfinitePast();  // reaction thread only
  const absl::Time start_ = absl::Now();  // for ServiceOptions::stream_rpc_finished

  absl::Mutex mu_;
  WriteQueue<v1::StreamResponse> writes_ ABSL_GUARDED_BY(mu_);
  bool reading_ ABSL_GUARDED_BY(mu_) = false;
  bool read_paused_ ABSL_GUARDED_BY(mu_) = false;  // queue full: resume in OnWriteDone
  bool timer_pending_ ABSL_GUARDED_BY(mu_) = false;
  bool batch_pending_ ABSL_GUARDED_BY(mu_) = false;  // slices of a batch still to step: no read
  std::string session_id_;  // for the log; set before the attach registers this sink

  // What a delayed call reaches: null once the reactor is done, so a late timer does nothing.
  struct TimerHandle {
    absl::Mutex mu;
    SampleStreamReactor* reactor ABSL_GUARDED_BY(mu);
  };
  std::shared_ptr<TimerHandle> handle_;

  // The rest of a batch, a slice per turn on `work`; then the reactor (if still there) reads on.
  static void PostSlice(BlockingWork* work, std::shared_ptr<TimerHandle> handle,
                        std::shared_ptr<server::Session> session);
  static void RunSlice(BlockingWork* work, std::shared_ptr<TimerHandle> handle,
                       std::shared_ptr<server::Session> session);
};

}  // namespace hotfire::service

#endif  // HOTFIRE_SERVICE_SAMPLE_STREAM_REACTOR_H_
