// A bench stream for the service tests: the synchronous client API with a reader thread that
// collects every response, so a test writes at its own pace and waits for what it expects.
#ifndef HOTFIRE_TESTS_SERVICE_TEST_STREAM_H_
#define HOTFIRE_TESTS_SERVICE_TEST_STREAM_H_

#include <atomic>
#include <cstring>
#include <functional>
#include <map>
#include <memory>
#include <thread>
#include <vector>

#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "grpcpp/grpcpp.h"
#include "gtest/gtest.h"
#include "hotfire/formats/outputs_proto.h"
#include "test_server.h"

namespace hotfire::service::testing {

class TestStream {
 public:
  // `read` false: the reader thread starts only when StartReading is called (a client that
  // stops reading).
  TestStream(v1::SessionService::Stub& stub, std::string_view token, bool read = true)
      : context_(TestServer::Context(token, 120)), stream_(stub.StreamSamples(context_.get())) {
    if (read) StartReading();
  }
  ~TestStream() {
    if (!finished_) {
      context_->TryCancel();
      Finish();
    }
  }

  void StartReading() {
    reader_ = std::thread([this] {
      v1::StreamResponse response;
      while (stream_->Read(&response)) {
        absl::MutexLock lock(&mu_);
        received_.push_back(response);
      }
      absl::MutexLock lock(&mu_);
      ended_ = true;
    });
  }

  bool Attach(const std::string& session_id, int64_t received_through = -1, uint64_t event_id = 0,
              v1::OutputMode mode = v1::OUTPUT_MODE_EVERY_SAMPLE) {
    v1::StreamRequest request;
    v1::Attach& attach = *request.mutable_attach();
    attach.set_session_id(session_id);
    attach.set_has_received_outputs(received_through >= 0);
    attach.set_received_outputs_through(received_through);
    attach.set_received_event_id(event_id);
    attach.set_mode(mode);
    attach.set_client("service_test");
    return stream_->Write(request);
  }
  bool Send(const v1::SampleBatch& batch) {
    v1::StreamRequest request;
    *request.mutable_batch() = batch;
    return stream_->Write(request);
  }
  bool Write(const v1::StreamRequest& request) { return stream_->Write(request); }
  void WritesDone() { stream_->WritesDone(); }
  void Cancel() { context_->TryCancel(); }

  // Waits until `done` holds over what was received (or the stream ended, or the timeout).
  bool WaitUntil(const std::function<bool(const std::vector<v1::StreamResponse>&)>& done,
                 absl::Duration timeout = absl::Seconds(60)) {
    absl::MutexLock lock(&mu_);
    auto ready = [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return ended_ || done(received_); };
    mu_.AwaitWithTimeout(absl::Condition(&ready), timeout);
    return done(received_);
  }
  // Waits for an acknowledgement covering `sequence`.
  bool WaitProcessed(int64_t sequence, absl::Duration timeout = absl::Seconds(60)) {
    return WaitUntil([sequence](const std::vector<v1::StreamResponse>& r) {
      for (auto it = r.rbegin(); it != r.rend(); ++it) {
        if (it->has_ack()) return it->ack().processed_through() >= sequence;
      }
      return false;
    }, timeout);
  }
  std::vector<v1::StreamResponse> Received() {
    absl::MutexLock lock(&mu_);
    return received_;
  }
  grpc::Status Finish() {
    if (reader_.joinable()) reader_.join();
    finished_ = true;
    return stream_->Finish();
  }

  // Every Outputs message received, by sequence number; a sequence seen twice fails the test.
  static std::map<int64_t, std::vector<DetectorOutput>> OutputsBySequence(const std::vector<v1::StreamResponse>& r,
                                                                          int detectors) {
    std::map<int64_t, std::vector<DetectorOutput>> rows;
    for (const v1::StreamResponse& response : r) {
      if (!response.has_outputs()) continue;
      auto unpacked = formats::OutputsFromProto(response.outputs(), detectors);
      EXPECT_TRUE(unpacked.ok()) << unpacked.status();
      for (int i = 0; i < response.outputs().t_ns_size(); ++i) {
        const int64_t sequence = response.outputs().first_sequence() + i;
        std::vector<DetectorOutput> row(unpacked->begin() + i * detectors, unpacked->begin() + (i + 1) * detectors);
        EXPECT_TRUE(rows.emplace(sequence, std::move(row)).second) << "sequence " << sequence << " received twice";
      }
    }
    return rows;
  }
  static std::vector<v1::AlarmEvent> Events(const std::vector<v1::StreamResponse>& r) {
    std::vector<v1::AlarmEvent> events;
    for (const v1::StreamResponse& response : r) {
      if (response.has_event()) events.push_back(response.event());
    }
    return events;
  }

 private:
  std::unique_ptr<grpc::ClientContext> context_;
  std::unique_ptr<grpc::ClientReaderWriter<v1::StreamRequest, v1::StreamResponse>> stream_;
  std::thread reader_;
  bool finished_ = false;
  absl::Mutex mu_;
  std::vector<v1::StreamResponse> received_ ABSL_GUARDED_BY(mu_);
  bool ended_ ABSL_GUARDED_BY(mu_) = false;
};

// Bitwise equality of two outputs (NaN equal to the same NaN).
inline bool SameOutput(const DetectorOutput& a, const DetectorOutput& b) {
  auto same = [](double x, double y) { return std::memcmp(&x, &y, sizeof x) == 0; };
  return same(a.residual, b.residual) && same(a.delta, b.delta) && same(a.s1, b.s1) && same(a.s2, b.s2) &&
         a.flag_s1 == b.flag_s1 && a.flag_s2 == b.flag_s2 && a.delta_at_floor == b.delta_at_floor &&
         a.state == b.state && a.input_fault == b.input_fault && same(a.estimate, b.estimate) &&
         same(a.nis, b.nis) && same(a.covariance, b.covariance);
}

}  // namespace hotfire::service::testing

#endif  // HOTFIRE_TESTS_SERVICE_TEST_STREAM_H_
