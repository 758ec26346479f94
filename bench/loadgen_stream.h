// LoadStream: one load-generator session's StreamSamples stream, on gRPC's callback client API
// (one ClientBidiReactor per stream: one read always posted, one write in flight).
//
// Why the callback API and not a thread per session: the paced scenario runs up to thousands of
// sessions on a 2-core machine that also runs the server. A blocking thread per stream would
// put thousands of threads and their context switches into the measurement; the reactors are
// driven by gRPC's own few poller threads instead, and the paced sends come from one (or a few,
// --scheduler_threads) scheduler threads that walk a fixed timetable.
//
// Modes: kWindow (throughput and memory): keeps up to `window` batches unacknowledged, sending
// the next as acknowledgements come back, optionally up to `sample_limit` samples. kPaced: a
// batch per Schedule call, timed from its scheduled send time to the Acknowledgement that
// covers it, so a stall anywhere (client, transport, server) is counted, not hidden.
//
// Thread-safe: the scheduler and gRPC's threads call in concurrently; state is under mu_.
#ifndef HOTFIRE_BENCH_LOADGEN_STREAM_H_
#define HOTFIRE_BENCH_LOADGEN_STREAM_H_

#include <time.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "grpcpp/grpcpp.h"
#include "hotfire/v1/session_service.grpc.pb.h"
#include "loadgen_workload.h"

namespace hotfire::bench {

// CLOCK_MONOTONIC, ns (steady_clock is CLOCK_MONOTONIC on Linux; the scheduler sleeps on it).
inline int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

inline void SleepUntilNs(int64_t t_ns) {
  timespec ts;
  ts.tv_sec = t_ns / 1'000'000'000;
  ts.tv_nsec = t_ns % 1'000'000'000;
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) != 0) {
  }
}

// What one stream measured. Durations in ns.
struct StreamStats {
  std::vector<int64_t> rtt_ns;           // paced: per measured batch, scheduled send -> its ack
  std::vector<int64_t> lag_ns;           // paced: per measured batch, scheduled -> handed to gRPC
  std::vector<int64_t> alarm_send_ns;    // RAISED: send of the batch with decided_sequence -> receipt
  std::vector<int64_t> alarm_sample_ns;  // RAISED: acquisition of the deciding sample -> receipt
  int64_t unacked_measured = 0;          // paced: measured batches never acknowledged
  int64_t measured_samples = 0;          // paced: samples of measured, acknowledged batches
  int64_t acked_samples = 0;
  int64_t output_samples = 0;            // samples covered by Outputs messages
  int64_t raised_events = 0;
  int64_t rejected_batches = 0;
};

// Counts streams attached and finished, for the scenario waiting on them. Outlives its streams.
class StreamGroup {
 public:
  void Attached() {
    absl::MutexLock lock(&mu_);
    ++attached_;
  }
  void Done(const grpc::Status& status) {
    absl::MutexLock lock(&mu_);
    ++done_;
    if (!status.ok() && status.error_code() != grpc::StatusCode::CANCELLED) {
      if (first_error_.empty()) {
        first_error_ = absl::StrCat("code ", static_cast<int>(status.error_code()), ": ", status.error_message());
      }
      ++errors_;
    }
  }
  // Waits until `n` streams are attached (or done: a failed attach counts), up to `timeout`.
  bool WaitAttached(int n, absl::Duration timeout) {
    absl::MutexLock lock(&mu_);
    auto ready = [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return attached_ + done_ >= n; };
    mu_.AwaitWithTimeout(absl::Condition(&ready), timeout);
    return attached_ >= n;
  }
  bool WaitDone(int n, absl::Duration timeout) {
    absl::MutexLock lock(&mu_);
    auto ready = [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return done_ >= n; };
    return mu_.AwaitWithTimeout(absl::Condition(&ready), timeout);
  }
  int errors() {
    absl::MutexLock lock(&mu_);
    return errors_;
  }
  std::string first_error() {
    absl::MutexLock lock(&mu_);
    return first_error_;
  }

 private:
  absl::Mutex mu_;
  int attached_ ABSL_GUARDED_BY(mu_) = 0;
  int done_ ABSL_GUARDED_BY(mu_) = 0;
  int errors_ ABSL_GUARDED_BY(mu_) = 0;
  std::string first_error_ ABSL_GUARDED_BY(mu_);
};

struct StreamPlan {
  enum class Kind { kWindow, kPaced };
  Kind kind = Kind::kWindow;
  int batch = 100;
  int window = 8;            // kWindow: batches unacknowledged at most
  int64_t sample_limit = 0;  // kWindow: stop after this many samples (0: no limit)
  PulseFault fault;
};

class LoadStream final : public grpc::ClientBidiReactor<v1::StreamRequest, v1::StreamResponse> {
 public:
  LoadStream(StreamGroup* group, std::shared_ptr<grpc::Channel> channel, const std::string& token,
             std::string session_id, const Workload* workload, StreamPlan plan)
      : group_(group), stub_(v1::SessionService::NewStub(channel)), workload_(workload), plan_(plan) {
    context_.AddMetadata("authorization", absl::StrCat("Bearer ", token));
    v1::Attach& attach = *attach_.mutable_attach();
    attach.set_session_id(std::move(session_id));
    attach.set_mode(v1::OUTPUT_MODE_EVERY_SAMPLE);
    attach.set_client("hotfire-loadgen/0.1");
  }

  // Opens the stream and attaches.
  void Start() {
    stub_->async()->StreamSamples(&context_, this);
    {
      absl::MutexLock lock(&mu_);
      writing_ = true;
    }
    // The hold keeps OnDone back while a write may still be started (the scheduler decides a
    // write under mu_ and starts it after unlocking); see ReleaseHoldLocked.
    AddHold();
    StartWrite(&attach_);
    StartRead(&response_);
    StartCall();
  }

  // kPaced: batches scheduled in [from, to) are measured.
  void SetMeasureWindow(int64_t from_ns, int64_t to_ns) {
    absl::MutexLock lock(&mu_);
    measure_from_ns_ = from_ns;
    measure_to_ns_ = to_ns;
  }

  // kWindow: starts sending.
  void Go() {
    Action action;
    {
      absl::MutexLock lock(&mu_);
      sending_ = true;
      TopUpLocked(NowNs());
      action = NextWriteLocked();
    }
    Act(action);
  }

  // kPaced: one batch, due at `scheduled_ns`.
  void Schedule(int64_t scheduled_ns) {
    Action action;
    {
      absl::MutexLock lock(&mu_);
      if (closing_ || ended_) return;
      pending_.push_back({next_sequence_, plan_.batch, scheduled_ns, 0});
      next_sequence_ += plan_.batch;
      action = NextWriteLocked();
    }
    Act(action);
  }

  void StopSending() {
    absl::MutexLock lock(&mu_);
    sending_ = false;
  }

  // Nothing waiting to be written or acknowledged.
  bool Drained() {
    absl::MutexLock lock(&mu_);
    return done_ || (pending_.empty() && in_flight_.empty());
  }
  int64_t acked_samples() const { return acked_samples_.load(std::memory_order_relaxed); }

  // Half-closes the stream once its last write is done; the server then finishes it.
  void Close() {
    Action action;
    {
      absl::MutexLock lock(&mu_);
      closing_ = true;
      sending_ = false;
      pending_.clear();
      action = NextWriteLocked();
    }
    Act(action);
  }
  void Cancel() { context_.TryCancel(); }

  // The figures; unacknowledged measured batches are counted here. Call after the stream is done.
  StreamStats TakeStats() {
    absl::MutexLock lock(&mu_);
    for (const BatchRecord& b : in_flight_) stats_.unacked_measured += Measured(b);
    for (const BatchRecord& b : pending_) stats_.unacked_measured += Measured(b);
    stats_.acked_samples = acked_samples_.load();
    return std::move(stats_);
  }

  void OnWriteDone(bool ok) override {
    Action action = Action::kNone;
    bool release = false;
    {
      absl::MutexLock lock(&mu_);
      writing_ = false;
      if (ok) {
        TopUpLocked(NowNs());
        action = NextWriteLocked();
      } else {
        ended_ = true;  // the stream broke: its read fails too, then OnDone
      }
      release = ReleaseHoldLocked();
    }
    Act(action);
    if (release) RemoveHold();
  }

  void OnReadDone(bool ok) override {
    if (!ok) {  // the server finished the stream (or it broke): no more writes
      bool release;
      {
        absl::MutexLock lock(&mu_);
        ended_ = true;
        release = ReleaseHoldLocked();
      }
      if (release) RemoveHold();
      return;
    }
    const int64_t now = NowNs();
    Action action = Action::kNone;
    bool attached = false;
    {
      absl::MutexLock lock(&mu_);
      switch (response_.message_case()) {
        case v1::StreamResponse::kAttached:
          attached = true;
          next_sequence_ = response_.attached().next_sequence();
          break;
        case v1::StreamResponse::kOutputs:
          stats_.output_samples += response_.outputs().t_ns_size();
          break;
        case v1::StreamResponse::kEvent:
          if (response_.event().kind() == v1::AlarmEvent::KIND_RAISED) OnRaisedLocked(response_.event(), now);
          break;
        case v1::StreamResponse::kAck:
          OnAckLocked(response_.ack().processed_through(), now);
          TopUpLocked(now);
          action = NextWriteLocked();
          break;
        case v1::StreamResponse::kRejected:
          ++stats_.rejected_batches;
          break;
        default:
          break;
      }
    }
    if (attached) group_->Attached();
    Act(action);
    StartRead(&response_);
  }

  void OnDone(const grpc::Status& status) override {
    {
      absl::MutexLock lock(&mu_);
      done_ = true;
    }
    group_->Done(status);  // last: the owner may delete this stream once every stream is done
  }

 private:
  struct BatchRecord {
    int64_t first = 0;
    int n = 0;
    int64_t scheduled_ns = 0;
    int64_t sent_ns = 0;
  };
  enum class Action { kNone, kWrite, kWritesDone };

  bool Measured(const BatchRecord& b) const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    return plan_.kind == StreamPlan::Kind::kPaced && b.scheduled_ns >= measure_from_ns_ &&
           b.scheduled_ns < measure_to_ns_;
  }

  void TopUpLocked(int64_t now) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    if (plan_.kind != StreamPlan::Kind::kWindow || !sending_ || closing_) return;
    while (pending_.size() + in_flight_.size() < static_cast<size_t>(plan_.window)) {
      int n = plan_.batch;
      if (plan_.sample_limit > 0) {
        if (next_sequence_ >= plan_.sample_limit) return;
        n = static_cast<int>(std::min<int64_t>(n, plan_.sample_limit - next_sequence_));
      }
      pending_.push_back({next_sequence_, n, now, 0});
      next_sequence_ += n;
    }
  }

  // What to start now that the state changed: the next batch if no write is in flight, or the
  // half-close once closing and idle. The batch is built here, under mu_: write_ is only
  // touched while no write is in flight.
  Action NextWriteLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    if (writing_ || ended_) return Action::kNone;
    if (!pending_.empty() && !closing_) {
      BatchRecord b = pending_.front();
      pending_.pop_front();
      workload_->Fill(b.first, b.n, plan_.fault, write_.mutable_batch());
      b.sent_ns = NowNs();
      if (Measured(b)) stats_.lag_ns.push_back(b.sent_ns - b.scheduled_ns);
      in_flight_.push_back(b);
      writing_ = true;
      return Action::kWrite;
    }
    if (closing_ && !writes_done_) {
      writes_done_ = writing_ = true;
      return Action::kWritesDone;
    }
    return Action::kNone;
  }

  void Act(Action action) {
    if (action == Action::kWrite) StartWrite(&write_);
    if (action == Action::kWritesDone) StartWritesDone();
  }

  void OnWritesDoneDone(bool /*ok*/) override {
    bool release;
    {
      absl::MutexLock lock(&mu_);
      writing_ = false;
      ended_ = true;  // nothing more will be written
      release = ReleaseHoldLocked();
    }
    if (release) RemoveHold();
  }

  // The hold goes once no write can start any more: the stream ended (or was half-closed) and
  // no write is decided or in flight.
  bool ReleaseHoldLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    if (hold_released_ || writing_ || !ended_) return false;
    hold_released_ = true;
    return true;
  }

  void OnAckLocked(int64_t processed_through, int64_t now) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    while (!in_flight_.empty() && in_flight_.front().first + in_flight_.front().n - 1 <= processed_through) {
      const BatchRecord& b = in_flight_.front();
      acked_samples_.fetch_add(b.n, std::memory_order_relaxed);
      if (Measured(b)) {
        stats_.rtt_ns.push_back(now - b.scheduled_ns);
        stats_.measured_samples += b.n;
      }
      recent_[recent_next_++ % recent_.size()] = b;
      in_flight_.pop_front();
    }
  }

  // Alarm latency: from the send of the batch that carried the deciding sample (and from that
  // sample's acquisition, had the bench sampled in real time: its batch is sent when its last
  // sample is taken) to the receipt of the RAISED event.
  void OnRaisedLocked(const v1::AlarmEvent& event, int64_t now) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    ++stats_.raised_events;
    const int64_t d = event.decided_sequence();
    const BatchRecord* found = nullptr;
    for (const BatchRecord& b : in_flight_) {
      if (d >= b.first && d < b.first + b.n) found = &b;
    }
    for (const BatchRecord& b : recent_) {
      if (b.n > 0 && d >= b.first && d < b.first + b.n) found = &b;
    }
    if (found == nullptr || !Measured(*found)) return;
    stats_.alarm_send_ns.push_back(now - found->sent_ns);
    const int64_t acquired = found->scheduled_ns - (found->first + found->n - 1 - d) * workload_->period_ns();
    stats_.alarm_sample_ns.push_back(now - acquired);
  }

  StreamGroup* const group_;
  grpc::ClientContext context_;
  std::unique_ptr<v1::SessionService::Stub> stub_;
  const Workload* const workload_;
  const StreamPlan plan_;
  v1::StreamRequest attach_;
  v1::StreamResponse response_;  // only the read in flight and its OnReadDone touch it
  std::atomic<int64_t> acked_samples_{0};

  absl::Mutex mu_;
  v1::StreamRequest write_ ABSL_GUARDED_BY(mu_);
  std::deque<BatchRecord> pending_ ABSL_GUARDED_BY(mu_);    // due, not yet written
  std::deque<BatchRecord> in_flight_ ABSL_GUARDED_BY(mu_);  // written, not yet acknowledged
  std::array<BatchRecord, 16> recent_ ABSL_GUARDED_BY(mu_){};  // the last acknowledged
  size_t recent_next_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t next_sequence_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t measure_from_ns_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t measure_to_ns_ ABSL_GUARDED_BY(mu_) = INT64_MAX;
  bool writing_ ABSL_GUARDED_BY(mu_) = false;
  bool sending_ ABSL_GUARDED_BY(mu_) = false;
  bool closing_ ABSL_GUARDED_BY(mu_) = false;
  bool writes_done_ ABSL_GUARDED_BY(mu_) = false;
  bool ended_ ABSL_GUARDED_BY(mu_) = false;  // no write may start any more
  bool hold_released_ ABSL_GUARDED_BY(mu_) = false;
  bool done_ ABSL_GUARDED_BY(mu_) = false;
  StreamStats stats_ ABSL_GUARDED_BY(mu_);
};

}  // namespace hotfire::bench

#endif  // HOTFIRE_BENCH_LOADGEN_STREAM_H_
