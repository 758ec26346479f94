// hotfire_noop_server: the transport's ceiling for hotfire_loadgen. A gRPC server that speaks
// hotfire.v1.SessionService.StreamSamples like hotfired (callback API, one reactor per stream,
// one write in flight, a bounded response queue that pauses reading when full) and answers
// every SampleBatch with the messages hotfired sends for it in OUTPUT_MODE_EVERY_SAMPLE: an
// Outputs of the same shape and byte size (t_ns plus --detectors DetectorSeries with all ten
// arrays filled, split at 4096 samples per message like SessionLimits::
// max_samples_per_output_message) followed by an Acknowledgement. It runs no detector, keeps no
// session and checks no token: whatever hotfired spends beyond this is the service's own cost.
//
// CreateSession returns a fresh session id and CloseSession an empty summary, so the load
// generator's code path is the same for both servers; the other methods are UNIMPLEMENTED.
//
// Thread-safe (gRPC's threads run the reactors; each reactor's state is under its mutex).
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "grpcpp/grpcpp.h"
#include "hotfire/detector_output.h"
#include "hotfire/formats/outputs_proto.h"
#include "hotfire/service/write_queue.h"
#include "hotfire/v1/session_service.grpc.pb.h"

ABSL_FLAG(std::string, listen, "127.0.0.1:0", "address:port to serve on (port 0: any free port)");
ABSL_FLAG(std::string, port_file, "", "if set, the chosen port is written to this file once listening");
ABSL_FLAG(int32_t, detectors, 2, "detector series in every Outputs message");
ABSL_FLAG(int32_t, max_batch_samples, 10'000, "largest batch answered (hotfired's default limit)");
ABSL_FLAG(int32_t, max_stream_queue, 64, "responses queued to a stream before reading pauses (hotfired's default)");
ABSL_FLAG(int32_t, max_samples_per_output_message, 4'096, "Outputs split like hotfired's");

namespace hotfire::bench {
namespace {

// Plausible outputs of a monitoring detector, precomputed once: the doubles are arbitrary
// finite values (a double costs 8 bytes on the wire whatever it holds) and the enums and flags
// are those of a quiet monitoring sample, so each varint takes one byte, as in hotfired's
// steady state.
std::vector<DetectorOutput> PlausibleRows(int samples, int detectors) {
  std::vector<DetectorOutput> rows(static_cast<size_t>(samples) * detectors);
  for (int i = 0; i < samples; ++i) {
    for (int d = 0; d < detectors; ++d) {
      DetectorOutput& o = rows[static_cast<size_t>(i) * detectors + d];
      o.residual = 120.0 * std::sin(0.01 * i + d);
      o.delta = 850.0 + d;
      o.s1 = 40.0 + 0.5 * (i % 97);
      o.s2 = 12.0 + 0.25 * (i % 89);
      o.flag_s1 = o.flag_s2 = o.delta_at_floor = false;
      o.state = DetectorState::kMonitoring;
      o.input_fault = InputFault::kNone;
      o.estimate = 1.53e-3 + 1e-9 * i;
      o.nis = 0.9 + 1e-4 * (i % 113);
      o.covariance = 2.5e-4 / (1.0 + i);
    }
  }
  return rows;
}

struct NoopOptions {
  int detectors = 2;
  int max_batch_samples = 10'000;
  size_t max_stream_queue = 64;
  size_t max_samples_per_output_message = 4'096;
};

class NoopStream final : public grpc::ServerBidiReactor<v1::StreamRequest, v1::StreamResponse> {
 public:
  NoopStream(const NoopOptions* options, const std::vector<DetectorOutput>* rows)
      : options_(options), rows_(rows) {
    reading_ = true;
    StartRead(&request_);
  }

  void OnReadDone(bool ok) override {
    if (!ok) {  // the client is done writing, or the stream broke
      RequestFinish(grpc::Status::OK);
      return;
    }
    switch (request_.message_case()) {
      case v1::StreamRequest::kAttach: {
        v1::StreamResponse response;
        v1::Attached& attached = *response.mutable_attached();
        attached.mutable_session()->set_session_id(request_.attach().session_id());
        attached.set_next_sequence(next_sequence_);
        attached.set_replayed_outputs_from(next_sequence_);
        Send(std::move(response));
        break;
      }
      case v1::StreamRequest::kBatch:
        Answer(request_.batch());
        break;
      default: {
        v1::StreamResponse response;
        response.mutable_control()->set_ok(true);
        Send(std::move(response));
        break;
      }
    }
    ContinueReading();
  }

  void OnWriteDone(bool ok) override {
    hotfire::service::WriteQueue<v1::StreamResponse>::AfterWrite next;
    v1::StreamResponse* start = nullptr;
    bool resume = false;
    {
      absl::MutexLock lock(&mu_);
      next = writes_.WriteDone(ok, grpc::Status::OK);
      if (next.start_write) start = writes_.in_flight();
      if (read_paused_ && !writes_.finish_requested() && writes_.queued() <= options_->max_stream_queue / 2) {
        read_paused_ = false;
        reading_ = resume = true;
      }
    }
    if (start != nullptr) StartWrite(start);
    if (next.finish) Finish(next.status);
    if (resume) StartRead(&request_);
  }

  void OnCancel() override { RequestFinish(grpc::Status(grpc::StatusCode::CANCELLED, "cancelled")); }
  void OnDone() override { delete this; }

 private:
  // What hotfired sends for a well-formed batch: the outputs, then the acknowledgement.
  void Answer(const v1::SampleBatch& batch) {
    const int n = batch.t_ns_size();
    if (n == 0 || n > options_->max_batch_samples) {
      v1::StreamResponse response;
      v1::BatchRejected& rejected = *response.mutable_rejected();
      rejected.set_first_sequence(batch.first_sequence());
      rejected.set_samples(n);
      rejected.set_reason(n == 0 ? v1::BatchRejected::REASON_EMPTY : v1::BatchRejected::REASON_TOO_LARGE);
      rejected.set_next_sequence(next_sequence_);
      Send(std::move(response));
      return;
    }
    const std::span<const int64_t> t(batch.t_ns().data(), static_cast<size_t>(n));
    const size_t chunk = options_->max_samples_per_output_message;
    const int detectors = options_->detectors;
    for (size_t begin = 0; begin < t.size(); begin += chunk) {
      const size_t count = std::min(chunk, t.size() - begin);
      v1::StreamResponse response;
      formats::AppendOutputs(batch.first_sequence() + static_cast<int64_t>(begin), t.subspan(begin, count),
                             std::span<const DetectorOutput>(rows_->data() + begin * detectors, count * detectors),
                             detectors, response.mutable_outputs());
      Send(std::move(response));
    }
    next_sequence_ = batch.first_sequence() + n;
    samples_processed_ += n;
    v1::StreamResponse ack;
    ack.mutable_ack()->set_processed_through(next_sequence_ - 1);
    ack.mutable_ack()->set_samples_processed(samples_processed_);
    Send(std::move(ack));
  }

  void Send(v1::StreamResponse response) {
    v1::StreamResponse* start = nullptr;
    {
      absl::MutexLock lock(&mu_);
      if (writes_.Push(std::move(response))) start = writes_.in_flight();
    }
    if (start != nullptr) StartWrite(start);
  }

  // The next read, unless the response queue is full (OnWriteDone resumes it): backpressure as
  // in hotfired, so a client that does not read is pushed back by gRPC flow control.
  void ContinueReading() {
    {
      absl::MutexLock lock(&mu_);
      reading_ = false;
      if (writes_.finish_requested()) return;
      if (writes_.queued() >= options_->max_stream_queue) {
        read_paused_ = true;
        return;
      }
      reading_ = true;
    }
    StartRead(&request_);
  }

  void RequestFinish(const grpc::Status& status) {
    bool finish = false;
    {
      absl::MutexLock lock(&mu_);
      finish = writes_.RequestFinish(status, hotfire::service::WriteQueue<v1::StreamResponse>::kKeepAll);
    }
    if (finish) Finish(status);
  }

  const NoopOptions* options_;
  const std::vector<DetectorOutput>* rows_;
  v1::StreamRequest request_;  // only touched by the read in flight and its OnReadDone
  int64_t next_sequence_ = 0;
  int64_t samples_processed_ = 0;
  absl::Mutex mu_;
  hotfire::service::WriteQueue<v1::StreamResponse> writes_ ABSL_GUARDED_BY(mu_);
  bool reading_ ABSL_GUARDED_BY(mu_) = false;
  bool read_paused_ ABSL_GUARDED_BY(mu_) = false;
};

class NoopService final : public v1::SessionService::CallbackService {
 public:
  explicit NoopService(NoopOptions options)
      : options_(options), rows_(PlausibleRows(options.max_batch_samples, options.detectors)) {}

  grpc::ServerUnaryReactor* CreateSession(grpc::CallbackServerContext* context, const v1::CreateSessionRequest* request,
                                          v1::CreateSessionResponse* response) override {
    v1::Session& session = *response->mutable_session();
    session.set_session_id(absl::StrCat("noop-", next_session_.fetch_add(1)));
    session.set_run_id(request->run_id());
    session.set_state(v1::SESSION_STATE_OPEN);
    response->set_created(true);
    grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
    reactor->Finish(grpc::Status::OK);
    return reactor;
  }

  grpc::ServerUnaryReactor* CloseSession(grpc::CallbackServerContext* context, const v1::CloseSessionRequest* request,
                                         v1::CloseSessionResponse* response) override {
    response->mutable_summary()->mutable_session()->set_session_id(request->session_id());
    response->mutable_summary()->mutable_session()->set_state(v1::SESSION_STATE_CLOSED);
    grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
    reactor->Finish(grpc::Status::OK);
    return reactor;
  }

  grpc::ServerBidiReactor<v1::StreamRequest, v1::StreamResponse>* StreamSamples(
      grpc::CallbackServerContext* /*context*/) override {
    return new NoopStream(&options_, &rows_);
  }

 private:
  const NoopOptions options_;
  const std::vector<DetectorOutput> rows_;
  std::atomic<int64_t> next_session_{1};
};

}  // namespace
}  // namespace hotfire::bench

int main(int argc, char** argv) {
  absl::SetProgramUsageMessage(
      "hotfire_noop_server [--listen 127.0.0.1:0] [--port_file F] [--detectors 2]\n"
      "Answers hotfire.v1 StreamSamples batches with outputs of hotfired's size, without detecting: the "
      "transport's ceiling for hotfire_loadgen.");
  absl::ParseCommandLine(argc, argv);
  // Debian builds Abseil without NDEBUG, so every Mutex::Lock also runs the deadlock detector
  // (GraphCycles) unless it is switched off.
  absl::SetMutexDeadlockDetectionMode(absl::OnDeadlockCycle::kIgnore);

  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);  // before gRPC starts its threads

  hotfire::bench::NoopOptions options;
  options.detectors = absl::GetFlag(FLAGS_detectors);
  options.max_batch_samples = absl::GetFlag(FLAGS_max_batch_samples);
  options.max_stream_queue = static_cast<size_t>(std::max(1, absl::GetFlag(FLAGS_max_stream_queue)));
  options.max_samples_per_output_message =
      static_cast<size_t>(std::max(1, absl::GetFlag(FLAGS_max_samples_per_output_message)));
  if (options.detectors < 1 || options.max_batch_samples < 1) {
    std::fprintf(stderr, "hotfire_noop_server: --detectors and --max_batch_samples must be >= 1\n");
    return 2;
  }
  hotfire::bench::NoopService service(options);

  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(absl::GetFlag(FLAGS_listen), grpc::InsecureServerCredentials(), &port);
  builder.RegisterService(&service);
  builder.SetMaxReceiveMessageSize(4 << 20);
  builder.SetMaxSendMessageSize(64 << 20);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (server == nullptr || port == 0) {
    std::fprintf(stderr, "hotfire_noop_server: cannot listen on %s\n", absl::GetFlag(FLAGS_listen).c_str());
    return 1;
  }
  if (const std::string port_file = absl::GetFlag(FLAGS_port_file); !port_file.empty()) {
    std::ofstream(port_file + ".tmp") << port << "\n";
    std::rename((port_file + ".tmp").c_str(), port_file.c_str());
  }
  std::fprintf(stderr, "hotfire_noop_server: listening on port %d, %d detectors\n", port, options.detectors);

  int sig = 0;
  sigwait(&signals, &sig);
  server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
  server->Wait();
  return 0;
}
