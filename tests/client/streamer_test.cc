// SampleStreamer against a real hotfired process on a loopback port (built beside this test in
// build/server/), with the example tenants of deploy/: take-over, the replay buffer's bound,
// controls and the bound on unacknowledged samples.
#include "hotfire/client/sample_streamer.h"

#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "absl/synchronization/mutex.h"
#include "hotfire/client/recording_batcher.h"
#include "hotfire/client/session_client.h"
#include "hotfire/formats/recording_csv.h"
#include "hotfire/formats/run_config_json.h"
#include "hotfire/formats/run_config_proto.h"
#include "support/command_result.h"
#include "support/example_tokens.h"
#include "support/loopback_hotfired.h"

namespace hotfire::client {
namespace {

namespace fs = std::filesystem;
const std::string kSource = HOTFIRE_SOURCE_DIR;

using hotfire::testing::ReadFile;

// The hotfired of this build (CMake passes its path and builds it first).
fs::path HotfiredPath() { return HOTFIRE_HOTFIRED_PATH; }

std::string DemoWriterToken() { return hotfire::testing::ExampleToken("demo", "writer"); }

// Counts what a stream delivers; thread-safe for the test's reads.
class CountingHandler final : public StreamHandler {
 public:
  void OnOutputs(const v1::Outputs& outputs) override {
    absl::MutexLock lock(&mu_);
    if (outputs.first_sequence() != next_output_) ++out_of_order_;
    next_output_ = outputs.first_sequence() + outputs.t_ns_size();
    samples_ += outputs.t_ns_size();
  }
  void OnControlResult(const v1::ControlResult& result) override {
    absl::MutexLock lock(&mu_);
    controls_.push_back(result);
  }
  int64_t samples() const {
    absl::MutexLock lock(&mu_);
    return samples_;
  }
  int out_of_order() const {
    absl::MutexLock lock(&mu_);
    return out_of_order_;
  }
  std::vector<v1::ControlResult> controls() const {
    absl::MutexLock lock(&mu_);
    return controls_;
  }

 private:
  mutable absl::Mutex mu_;
  int64_t samples_ = 0;
  int64_t next_output_ = 0;
  int out_of_order_ = 0;
  std::vector<v1::ControlResult> controls_;
};

class StreamerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() / ("hotfire_streamer_" + std::to_string(::getpid())));
    fs::create_directories(*dir_);
    server_ = new hotfire::testing::LoopbackHotfired(*dir_);
    port_ = server_->port();
    auto recording = formats::ReadRecordingCsv(kSource + "/tests/data/reference_run/recording.csv");
    auto config = formats::ReadRunConfigJson(kSource + "/configs/reference_run.json");
    if (recording.ok() && config.ok()) {
      recording_ = new Recording(*std::move(recording));
      config_ = new RunConfig(*std::move(config));
    }
  }
  static void TearDownTestSuite() {
    delete server_;  // stops it
    server_ = nullptr;
    fs::remove_all(*dir_);
    delete dir_;
    delete recording_;
    delete config_;
    // Each test suite of this fixture (StreamerBoundTest too) starts its own server.
    dir_ = nullptr;
    recording_ = nullptr;
    config_ = nullptr;
    port_ = 0;
  }

  void SetUp() override {
    ASSERT_TRUE(fs::exists(HotfiredPath())) << HotfiredPath();
    ASSERT_GT(port_, 0) << server_->log();
    ASSERT_NE(recording_, nullptr);
    connection_.target = "127.0.0.1:" + std::to_string(port_);
    connection_.token = DemoWriterToken();
    absl::StatusOr<SessionClient> client = SessionClient::Connect(connection_);
    ASSERT_TRUE(client.ok()) << client.status();
    client_.emplace(*std::move(client));
  }

  std::string CreateSession(const std::string& run_id) {
    v1::CreateSessionRequest request;
    request.set_run_id(run_id);
    *request.mutable_config() = formats::RunConfigToProto(*config_);
    request.mutable_config()->set_run_id(run_id);
    absl::StatusOr<v1::CreateSessionResponse> created = client_->CreateSession(request);
    EXPECT_TRUE(created.ok()) << created.status();
    return created.ok() ? created->session().session_id() : "";
  }

  absl::StatusOr<std::unique_ptr<SampleStreamer>> Start(const std::string& session, StreamHandler* handler,
                                                        StreamerOptions options = {}) {
    return SampleStreamer::Start(client_->channel(), connection_, session, handler, options);
  }

  static fs::path* dir_;
  static hotfire::testing::LoopbackHotfired* server_;
  static int port_;
  static Recording* recording_;
  static RunConfig* config_;
  ConnectionOptions connection_;
  std::optional<SessionClient> client_;
};

fs::path* StreamerTest::dir_ = nullptr;
hotfire::testing::LoopbackHotfired* StreamerTest::server_ = nullptr;
int StreamerTest::port_ = 0;
Recording* StreamerTest::recording_ = nullptr;
RunConfig* StreamerTest::config_ = nullptr;

TEST_F(StreamerTest, NumbersBatchesFromTheSessionsNextSequenceAndDeliversEveryOutputOnce) {
  const std::string session = CreateSession("streamer_basic");
  CountingHandler handler;
  auto streamer = Start(session, &handler);
  ASSERT_TRUE(streamer.ok()) << streamer.status();
  EXPECT_EQ((*streamer)->attached().next_sequence(), 0);
  absl::StatusOr<RecordingBatcher> batcher = RecordingBatcher::Create(*recording_, *config_, 333);
  ASSERT_TRUE(batcher.ok());
  for (int64_t b = 0; b < 10; ++b) {
    absl::StatusOr<int64_t> sequence = (*streamer)->Send(batcher->Batch(b));
    ASSERT_TRUE(sequence.ok()) << sequence.status();
    EXPECT_EQ(*sequence, 333 * b);
  }
  ASSERT_TRUE((*streamer)->Finish().ok());
  EXPECT_EQ(handler.samples(), 3330);
  EXPECT_EQ(handler.out_of_order(), 0);
  EXPECT_EQ((*streamer)->stats().processed_through, 3329);
  EXPECT_EQ((*streamer)->stats().unacked_samples, 0);
  EXPECT_EQ((*streamer)->Send(batcher->Batch(10)).status().code(), absl::StatusCode::kFailedPrecondition);
}

TEST_F(StreamerTest, ABatchTheServerWouldRejectIsRefusedBeforeSending) {
  const std::string session = CreateSession("streamer_bad_batch");
  CountingHandler handler;
  auto streamer = Start(session, &handler);
  ASSERT_TRUE(streamer.ok()) << streamer.status();
  absl::StatusOr<RecordingBatcher> batcher = RecordingBatcher::Create(*recording_, *config_, 10);
  ASSERT_TRUE(batcher.ok());
  v1::SampleBatch ragged = batcher->Batch(0);
  ragged.mutable_columns(1)->mutable_values()->RemoveLast();
  EXPECT_EQ((*streamer)->Send(ragged).status().code(), absl::StatusCode::kInvalidArgument);
  v1::SampleBatch unknown = batcher->Batch(0);
  unknown.mutable_columns(0)->set_channel("nope");
  const absl::Status s = (*streamer)->Send(unknown).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("'nope'"), absl::string_view::npos) << s;
  EXPECT_EQ((*streamer)->Send(v1::SampleBatch()).status().code(), absl::StatusCode::kInvalidArgument);
  // Nothing was consumed: the next good batch still starts at 0.
  absl::StatusOr<int64_t> sequence = (*streamer)->Send(batcher->Batch(0));
  ASSERT_TRUE(sequence.ok());
  EXPECT_EQ(*sequence, 0);
  EXPECT_TRUE((*streamer)->Finish().ok());
}

TEST_F(StreamerTest, AnotherClientsAttachTakesOverAndTheFirstStopsWithAbortedWithoutFighting) {
  const std::string session = CreateSession("streamer_takeover");
  absl::StatusOr<RecordingBatcher> batcher = RecordingBatcher::Create(*recording_, *config_, 100);
  ASSERT_TRUE(batcher.ok());
  CountingHandler first_handler;
  auto first = Start(session, &first_handler);
  ASSERT_TRUE(first.ok()) << first.status();
  for (int64_t b = 0; b < 5; ++b) ASSERT_TRUE((*first)->Send(batcher->Batch(b)).ok());
  // Wait until the first stream's samples are processed, so the take-over point is known.
  for (int i = 0; i < 200 && (*first)->stats().processed_through < 499; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_EQ((*first)->stats().processed_through, 499);

  CountingHandler second_handler;
  StreamerOptions options;
  options.received_outputs_through = 499;  // the second client has what the first received
  auto second = Start(session, &second_handler, options);
  ASSERT_TRUE(second.ok()) << second.status();
  EXPECT_TRUE((*second)->attached().took_over());
  EXPECT_EQ((*second)->attached().next_sequence(), 500);
  EXPECT_EQ((*second)->next_sequence(), 500);

  const absl::Status ended = (*first)->Finish();
  EXPECT_EQ(ended.code(), absl::StatusCode::kAborted) << ended;
  EXPECT_NE(ended.message().find("taken over"), absl::string_view::npos) << ended;
  EXPECT_EQ((*first)->stats().attaches, 1) << "the first client must not re-attach";
  EXPECT_EQ((*first)->stats().reconnects, 0);
  EXPECT_EQ((*first)->Send(batcher->Batch(5)).status().code(), absl::StatusCode::kAborted);

  absl::StatusOr<int64_t> sequence = (*second)->Send(batcher->Batch(5));
  ASSERT_TRUE(sequence.ok()) << sequence.status();
  EXPECT_EQ(*sequence, 500);
  EXPECT_TRUE((*second)->Finish().ok());
  EXPECT_EQ(second_handler.samples(), 100);
}

TEST_F(StreamerTest, AskingForOutputsPastTheReplayBufferStopsWithOutOfRange) {
  const std::string session = CreateSession("streamer_out_of_range");
  absl::StatusOr<RecordingBatcher> batcher = RecordingBatcher::Create(*recording_, *config_, 5000);
  ASSERT_TRUE(batcher.ok());
  {
    CountingHandler handler;
    StreamerOptions options;
    options.mode = v1::OUTPUT_MODE_CHANGES;
    auto streamer = Start(session, &handler, options);
    ASSERT_TRUE(streamer.ok()) << streamer.status();
    for (int64_t b = 0; b < batcher->batch_count(); ++b) ASSERT_TRUE((*streamer)->Send(batcher->Batch(b)).ok());
    ASSERT_TRUE((*streamer)->Finish().ok());
  }
  // A client that has nothing asks for all 60 000 samples' outputs: more than the server keeps.
  CountingHandler handler;
  const absl::Status s = Start(session, &handler).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kOutOfRange) << s;
}

TEST_F(StreamerTest, ControlsAreAnsweredInOrderAfterTheBatchesQueuedBeforeThem) {
  const std::string session = CreateSession("streamer_controls");
  absl::StatusOr<RecordingBatcher> batcher = RecordingBatcher::Create(*recording_, *config_, 100);
  ASSERT_TRUE(batcher.ok());
  CountingHandler handler;
  auto streamer = Start(session, &handler);
  ASSERT_TRUE(streamer.ok()) << streamer.status();
  ASSERT_TRUE((*streamer)->Send(batcher->Batch(0)).ok());
  ASSERT_TRUE((*streamer)->Arm("rls_c", false).ok());
  ASSERT_TRUE((*streamer)->Send(batcher->Batch(1)).ok());
  ASSERT_TRUE((*streamer)->Arm("no_such_detector", true).ok());
  EXPECT_EQ((*streamer)->Acknowledge(1, "").code(), absl::StatusCode::kInvalidArgument);
  ASSERT_TRUE((*streamer)->Finish().ok());
  const std::vector<v1::ControlResult> results = handler.controls();
  ASSERT_EQ(results.size(), 2u);
  EXPECT_TRUE(results[0].ok()) << results[0].message();
  EXPECT_EQ(results[0].applied_from_sequence(), 100);
  EXPECT_EQ(results[0].arm().detector(), "rls_c");
  EXPECT_FALSE(results[1].ok());
  EXPECT_NE(results[1].message().find("no_such_detector"), std::string::npos) << results[1].message();
}

class StreamerBoundTest : public StreamerTest, public ::testing::WithParamInterface<int64_t> {};

TEST_P(StreamerBoundTest, NeverHoldsMoreThanTheBoundOfUnacknowledgedSamples) {
  const int64_t bound = GetParam();
  const std::string session = CreateSession("streamer_bound_" + std::to_string(bound));
  absl::StatusOr<RecordingBatcher> batcher = RecordingBatcher::Create(*recording_, *config_, 50);
  ASSERT_TRUE(batcher.ok());
  CountingHandler handler;
  StreamerOptions options;
  options.max_unacked_samples = bound;
  auto streamer = Start(session, &handler, options);
  ASSERT_TRUE(streamer.ok()) << streamer.status();
  for (int64_t b = 0; b < 200; ++b) {
    ASSERT_TRUE((*streamer)->Send(batcher->Batch(b)).ok());
    // A batch larger than the bound still goes, alone.
    EXPECT_LE((*streamer)->stats().unacked_samples, std::max<int64_t>(bound, 50));
  }
  ASSERT_TRUE((*streamer)->Finish().ok());
  EXPECT_EQ(handler.samples(), 10'000);
}

INSTANTIATE_TEST_SUITE_P(Bounds, StreamerBoundTest, ::testing::Values(1, 50, 120, 1000));

}  // namespace
}  // namespace hotfire::client
