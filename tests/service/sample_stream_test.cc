// The bench stream end to end through gRPC: equality with the offline engine at several batch
// sizes, in-band rejections, resume, take-over, backpressure and arming.
#include <algorithm>
#include <cstring>
#include <random>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "grpcpp/generic/generic_stub.h"
#include "gtest/gtest.h"
#include "test_server.h"
#include "test_stream.h"

namespace hotfire::service::testing {
namespace {

// Streams samples [0, n) of the reference run in batches of `batch` and waits for all of them.
void StreamAll(TestStream& stream, int64_t n, int64_t batch, int64_t first = 0) {
  const ReferenceRun& run = ReferenceRun::Get();
  for (int64_t begin = first; begin < n; begin += batch) {
    ASSERT_TRUE(stream.Send(run.Batch(begin, std::min(n, begin + batch), begin)));
  }
  ASSERT_TRUE(stream.WaitProcessed(n - 1)) << "not all samples were acknowledged";
}

void ExpectEqualsOffline(const std::map<int64_t, std::vector<DetectorOutput>>& rows,
                         const ReferenceRun::Offline& offline, int64_t n) {
  ASSERT_EQ(static_cast<int64_t>(rows.size()), n);
  for (const auto& [sequence, row] : rows) {
    ASSERT_LT(sequence, n);
    for (int d = 0; d < offline.detectors; ++d) {
      ASSERT_TRUE(SameOutput(row[d], offline.outputs[sequence * offline.detectors + d]))
          << "sequence " << sequence << " detector " << d;
    }
  }
}

void ExpectSameEvents(const std::vector<v1::AlarmEvent>& events, const std::vector<AlarmEvent>& offline) {
  std::vector<v1::AlarmEvent> engine;  // acknowledgements are the service's, not the engine's
  for (const auto& e : events) {
    if (e.kind() != v1::AlarmEvent::KIND_ACKNOWLEDGED) engine.push_back(e);
  }
  ASSERT_EQ(engine.size(), offline.size());
  for (size_t i = 0; i < offline.size(); ++i) {
    EXPECT_EQ(engine[i].id(), i + 1);
    EXPECT_EQ(engine[i].kind(), offline[i].kind == AlarmEvent::Kind::kRaised ? v1::AlarmEvent::KIND_RAISED
                                                                              : v1::AlarmEvent::KIND_CLEARED);
    EXPECT_EQ(engine[i].detector(), offline[i].detector);
    EXPECT_EQ(static_cast<int>(engine[i].direction()), static_cast<int>(offline[i].direction));
    EXPECT_EQ(engine[i].start_ns(), offline[i].start_ns);
    EXPECT_EQ(engine[i].end_ns(), offline[i].end_ns);
    EXPECT_EQ(engine[i].decided_ns(), offline[i].decided_ns);
  }
}

class BatchSizeTest : public ::testing::TestWithParam<int64_t> {};

TEST_P(BatchSizeTest, OutputsAndEventsEqualTheOfflineEngineBitForBit) {
  const int64_t batch = GetParam();
  const ReferenceRun& run = ReferenceRun::Get();
  // Batches of one sample cost a message each way: a 6 s prefix keeps the test short.
  const int64_t n = batch == 1 ? 6'000 : run.recording.size();
  TestServer server;
  const v1::Session session = server.CreateReference("equality");
  TestStream stream(server.stub(), kWriterToken);
  ASSERT_TRUE(stream.Attach(session.session_id()));
  StreamAll(stream, n, batch);
  const ReferenceRun::Offline offline = run.RunOffline(n);
  ExpectEqualsOffline(TestStream::OutputsBySequence(stream.Received(), offline.detectors), offline, n);
  ExpectSameEvents(TestStream::Events(stream.Received()), offline.events);
  stream.WritesDone();
  EXPECT_TRUE(stream.Finish().ok());
}

// (With the reference run's 4 detectors, a batch of 10 000 is stepped in 3 slices of at most
// 4 096 samples by default: SessionLimits::slice_detector_steps.)
INSTANTIATE_TEST_SUITE_P(Sizes, BatchSizeTest, ::testing::Values(1, 50, 997, 10'000));

TEST(SampleStreamTest, BatchesSteppedInManySlicesOffTheReactionGiveTheOfflineOutputsAndOneAckEach) {
  const ReferenceRun& run = ReferenceRun::Get();
  server::SessionLimits limits;
  limits.slice_detector_steps = 4 * 50;  // 50-sample slices: a batch of 997 takes 20
  ServiceOptions options;
  options.slice_threads = 2;  // slices of several streams interleave on them
  TestServer server(limits, {}, options);
  constexpr int kStreams = 2;
  constexpr int64_t kBatch = 997;
  const int64_t n = run.recording.size();
  std::vector<std::unique_ptr<TestStream>> streams;
  for (int i = 0; i < kStreams; ++i) {
    const v1::Session session = server.CreateReference(absl::StrCat("sliced-", i));
    streams.push_back(std::make_unique<TestStream>(server.stub(), kWriterToken));
    ASSERT_TRUE(streams.back()->Attach(session.session_id()));
  }
  // Every batch of both streams is sent at once: the reactors hold the next reads back while a
  // batch's slices are stepped, and gRPC's flow control holds the clients.
  for (int64_t begin = 0; begin < n; begin += kBatch) {
    for (auto& stream : streams) ASSERT_TRUE(stream->Send(run.Batch(begin, std::min(n, begin + kBatch), begin)));
  }
  const ReferenceRun::Offline offline = run.RunOffline(n);
  for (auto& stream : streams) {
    ASSERT_TRUE(stream->WaitProcessed(n - 1)) << "not all samples were acknowledged";
    const std::vector<v1::StreamResponse> received = stream->Received();
    ExpectEqualsOffline(TestStream::OutputsBySequence(received, offline.detectors), offline, n);
    ExpectSameEvents(TestStream::Events(received), offline.events);
    // Outputs in sequence order, and one acknowledgement per batch, each after its batch's last
    // output and covering exactly it.
    std::vector<int64_t> acks;
    int64_t next_output = 0;
    for (const v1::StreamResponse& response : received) {
      if (response.has_outputs()) {
        ASSERT_EQ(response.outputs().first_sequence(), next_output);
        next_output += response.outputs().t_ns_size();
      }
      if (response.has_ack() && response.ack().processed_through() >= 0) {  // not the attach's
        acks.push_back(response.ack().processed_through());
        EXPECT_EQ(response.ack().processed_through(), next_output - 1);
      }
    }
    ASSERT_EQ(static_cast<int64_t>(acks.size()), (n + kBatch - 1) / kBatch);
    for (size_t i = 0; i < acks.size(); ++i) EXPECT_EQ(acks[i], std::min(n, static_cast<int64_t>(i + 1) * kBatch) - 1);
    stream->WritesDone();
    EXPECT_TRUE(stream->Finish().ok());
  }
}

TEST(SampleStreamTest, StreamWithoutAttachFirstEndsWithFailedPrecondition) {
  TestServer server;
  server.CreateReference("no-attach");
  TestStream stream(server.stub(), kWriterToken);
  ASSERT_TRUE(stream.Send(ReferenceRun::Get().Batch(0, 10, 0)));
  const grpc::Status status = stream.Finish();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_TRUE(absl::StrContains(status.error_message(), "must be an attach")) << status.error_message();
}

TEST(SampleStreamTest, AttachToAnotherTenantsSessionIsNotFound) {
  TestServer server;
  const v1::Session session = server.CreateReference("isolated");
  TestStream stream(server.stub(), kOtherWriterToken);
  ASSERT_TRUE(stream.Attach(session.session_id()));
  const grpc::Status status = stream.Finish();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_FALSE(absl::StrContains(status.error_message(), "bench")) << "leaks the owner: " << status.error_message();
}

TEST(SampleStreamTest, ViewerCannotStream) {
  TestServer server;
  const v1::Session session = server.CreateReference("viewer");
  TestStream stream(server.stub(), kViewerToken);
  ASSERT_TRUE(stream.Attach(session.session_id()) || true);
  EXPECT_EQ(stream.Finish().error_code(), grpc::StatusCode::PERMISSION_DENIED);
}

// A frame on the bench stream that is not a StreamRequest at all (bytes a broken client or a
// corrupting middlebox sends): the stream ends with INVALID_ARGUMENT naming the frame, nothing
// of it or after it is processed, and the session is untouched for the next attach. The frames
// are written raw, through a generic stub, since a typed stub cannot send such bytes.
TEST(SampleStreamTest, AFrameThatDoesNotParseEndsTheStreamWithInvalidArgumentNamingIt) {
  const ReferenceRun& run = ReferenceRun::Get();
  TestServer server;
  const v1::Session session = server.CreateReference("garbage");
  grpc::GenericStub generic(grpc::CreateChannel(absl::StrCat("127.0.0.1:", server.port()),
                                                grpc::InsecureChannelCredentials()));
  grpc::CompletionQueue cq;
  auto context = TestServer::Context(kWriterToken);
  std::unique_ptr<grpc::GenericClientAsyncReaderWriter> call =
      generic.PrepareCall(context.get(), "/hotfire.v1.SessionService/StreamSamples", &cq);
  const auto wait = [&cq](intptr_t tag) {
    void* got = nullptr;
    bool ok = false;
    EXPECT_TRUE(cq.Next(&got, &ok));
    EXPECT_EQ(reinterpret_cast<intptr_t>(got), tag);
    return ok;
  };
  const auto frame = [](const std::string& bytes) {
    grpc::Slice slice(bytes);
    return grpc::ByteBuffer(&slice, 1);
  };
  call->StartCall(reinterpret_cast<void*>(1));
  ASSERT_TRUE(wait(1));
  v1::StreamRequest attach;
  attach.mutable_attach()->set_session_id(session.session_id());
  attach.mutable_attach()->set_has_received_outputs(true);
  attach.mutable_attach()->set_received_outputs_through(-1);
  v1::StreamRequest batch;
  *batch.mutable_batch() = run.Batch(0, 100, 0);
  // 0xff...: field 15 of wire type 7, which no protobuf message has.
  for (const std::string& bytes : {attach.SerializeAsString(), std::string("\xff\xff\xff\xff", 4),
                                   batch.SerializeAsString()}) {
    grpc::ByteBuffer buffer = frame(bytes);
    call->Write(buffer, reinterpret_cast<void*>(2));
    if (!wait(2)) break;  // the server may have ended the call already
  }
  call->WritesDone(reinterpret_cast<void*>(3));
  wait(3);
  for (;;) {  // drain what the server sent (Attached) until the end
    grpc::ByteBuffer response;
    call->Read(&response, reinterpret_cast<void*>(4));
    if (!wait(4)) break;
  }
  grpc::Status status;
  call->Finish(&status, reinterpret_cast<void*>(5));
  ASSERT_TRUE(wait(5));
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << status.error_message();
  EXPECT_TRUE(absl::StrContains(status.error_message(), "message 2 of the stream is not a hotfire.v1.StreamRequest"))
      << status.error_message();
  cq.Shutdown();
  // The batch after it was not processed, and the session takes the next attach.
  absl::StatusOr<std::shared_ptr<server::Session>> held = server.registry().Find("bench", session.session_id());
  ASSERT_TRUE(held.ok());
  EXPECT_EQ((*held)->Snapshot().next_sequence(), 0);
  EXPECT_FALSE((*held)->Snapshot().attached());
  TestStream again(server.stub(), kWriterToken);
  ASSERT_TRUE(again.Attach(session.session_id()));
  StreamAll(again, 100, 100);
}

TEST(SampleStreamTest, BadBatchesAreRejectedInBandAndLaterOutputsAreUnaffected) {
  const ReferenceRun& run = ReferenceRun::Get();
  TestServer server;
  const v1::Session session = server.CreateReference("rejections");
  TestStream stream(server.stub(), kWriterToken);
  ASSERT_TRUE(stream.Attach(session.session_id()));
  ASSERT_TRUE(stream.Send(run.Batch(0, 1000, 0)));
  // A gap: nothing consumed, the expected sequence named.
  ASSERT_TRUE(stream.Send(run.Batch(1500, 1600, 1500)));
  // A ragged batch at the right place: its 100 sequence numbers are consumed (skipped).
  v1::SampleBatch ragged = run.Batch(1000, 1100, 1000);
  ragged.mutable_columns(2)->mutable_values()->RemoveLast();
  ASSERT_TRUE(stream.Send(ragged));
  // An unknown channel: consumed as well.
  v1::SampleBatch unknown = run.Batch(1100, 1200, 1100);
  unknown.mutable_columns(0)->set_channel("p_inlet");
  ASSERT_TRUE(stream.Send(unknown));
  ASSERT_TRUE(stream.Send(run.Batch(1200, 3000, 1200)));
  ASSERT_TRUE(stream.WaitProcessed(2999));

  std::vector<v1::BatchRejected> rejections;
  for (const auto& r : stream.Received()) {
    if (r.has_rejected()) rejections.push_back(r.rejected());
  }
  ASSERT_EQ(rejections.size(), 3u);
  EXPECT_EQ(rejections[0].reason(), v1::BatchRejected::REASON_SEQUENCE_GAP);
  EXPECT_FALSE(rejections[0].consumed());
  EXPECT_EQ(rejections[0].next_sequence(), 1000);
  EXPECT_TRUE(absl::StrContains(rejections[0].message(), "1000")) << rejections[0].message();
  EXPECT_EQ(rejections[1].reason(), v1::BatchRejected::REASON_RAGGED);
  EXPECT_TRUE(rejections[1].consumed());
  EXPECT_EQ(rejections[1].first_sequence(), 1000);
  EXPECT_TRUE(absl::StrContains(rejections[1].message(), "q")) << rejections[1].message();
  EXPECT_EQ(rejections[2].reason(), v1::BatchRejected::REASON_UNKNOWN_CHANNEL);
  EXPECT_TRUE(absl::StrContains(rejections[2].message(), "p_inlet")) << rejections[2].message();

  // The engine saw samples [0, 1000) and [1200, 3000): compare with exactly that offline.
  auto core = formats::RunConfigFromProto(run.config);
  ASSERT_TRUE(core.ok());
  auto monitor = RunMonitor::Create(*core);
  ASSERT_TRUE(monitor.ok());
  std::vector<DetectorOutput> row(monitor->detector_count());
  std::vector<double> raw(run.recording.channel_names.size());
  std::vector<AlarmEvent> events;
  const auto rows = TestStream::OutputsBySequence(stream.Received(), monitor->detector_count());
  EXPECT_EQ(rows.size(), 2800u);
  for (int64_t i = 0; i < 3000; ++i) {
    if (i >= 1000 && i < 1200) {
      EXPECT_EQ(rows.count(i), 0u) << "rejected sample " << i << " has outputs";
      continue;
    }
    for (size_t c = 0; c < raw.size(); ++c) raw[c] = run.recording.columns[c][i];
    monitor->Step(run.recording.time_ns[i], raw, row, &events);
    ASSERT_EQ(rows.count(i), 1u) << i;
    for (int d = 0; d < monitor->detector_count(); ++d) ASSERT_TRUE(SameOutput(rows.at(i)[d], row[d])) << i;
  }
  stream.WritesDone();
  EXPECT_TRUE(stream.Finish().ok());
}

TEST(SampleStreamTest, ResumeAfterABrokenStreamLosesAndRepeatsNothing) {
  const ReferenceRun& run = ReferenceRun::Get();
  const int64_t n = 20'000;
  TestServer server;
  const v1::Session session = server.CreateReference("resume");
  std::mt19937_64 random(7);
  std::map<int64_t, std::vector<DetectorOutput>> rows;
  std::vector<v1::AlarmEvent> events;
  int64_t sent = 0;
  const ReferenceRun::Offline offline = run.RunOffline(n);
  for (int attempt = 0; sent < n && attempt < 100; ++attempt) {
    auto stub = server.NewStub();  // a new connection each time, as after a network break
    TestStream stream(*stub, kWriterToken);
    const int64_t received_through = rows.empty() ? -1 : rows.rbegin()->first;
    ASSERT_TRUE(stream.Attach(session.session_id(), received_through, events.empty() ? 0 : events.back().id()));
    ASSERT_TRUE(stream.WaitUntil([](const auto& r) { return !r.empty(); }));
    const std::vector<v1::StreamResponse> first = stream.Received();
    ASSERT_TRUE(first[0].has_attached()) << first[0].DebugString();
    int64_t next = first[0].attached().next_sequence();
    EXPECT_EQ(first[0].attached().resumed(), attempt > 0);
    // Send a random stretch, then break the stream without waiting for the acknowledgement.
    const int64_t stop = std::min(n, next + static_cast<int64_t>(random() % 6000) + 500);
    for (int64_t begin = next; begin < stop; begin += 137) {
      ASSERT_TRUE(stream.Send(run.Batch(begin, std::min(stop, begin + 137), begin)));
    }
    if (stop == n) {
      ASSERT_TRUE(stream.WaitProcessed(n - 1));
    }
    // At least the first batch is processed (so every attempt makes progress), then the break
    // comes at a random later point.
    ASSERT_TRUE(stream.WaitProcessed(next));
    absl::SleepFor(absl::Milliseconds(random() % 50));
    stream.Cancel();
    stream.Finish();
    for (auto& [sequence, row] : TestStream::OutputsBySequence(stream.Received(), offline.detectors)) {
      if (rows.count(sequence)) {
        ADD_FAILURE() << "sequence " << sequence << " delivered on two streams";
      }
      rows.emplace(sequence, row);
    }
    for (const auto& e : TestStream::Events(stream.Received())) {
      if (!events.empty()) {
        ASSERT_GT(e.id(), events.back().id()) << "event repeated";
      }
      events.push_back(e);
    }
    // What the server processed is what the client must continue from.
    v1::GetSessionRequest get;
    get.set_session_id(session.session_id());
    v1::Session now;
    ASSERT_TRUE(server.stub().GetSession(TestServer::Context(kViewerToken).get(), get, &now).ok());
    sent = now.next_sequence();
  }
  ASSERT_EQ(sent, n);
  // A last attach collects what the final broken stream did not deliver.
  TestStream last(server.stub(), kWriterToken);
  ASSERT_TRUE(last.Attach(session.session_id(), rows.empty() ? -1 : rows.rbegin()->first,
                          events.empty() ? 0 : events.back().id()));
  ASSERT_TRUE(last.WaitUntil([](const auto& r) { return !r.empty() && r.back().has_ack(); }));
  for (auto& [sequence, row] : TestStream::OutputsBySequence(last.Received(), offline.detectors)) {
    EXPECT_EQ(rows.count(sequence), 0u) << "sequence " << sequence << " replayed twice";
    rows.emplace(sequence, row);
  }
  for (const auto& e : TestStream::Events(last.Received())) events.push_back(e);
  ExpectEqualsOffline(rows, offline, n);
  ExpectSameEvents(events, offline.events);
}

TEST(SampleStreamTest, ANewAttachTakesOverAStaleStream) {
  const ReferenceRun& run = ReferenceRun::Get();
  TestServer server;
  const v1::Session session = server.CreateReference("takeover");
  TestStream stale(server.stub(), kWriterToken);
  ASSERT_TRUE(stale.Attach(session.session_id()));
  ASSERT_TRUE(stale.Send(run.Batch(0, 100, 0)));
  ASSERT_TRUE(stale.WaitProcessed(99));
  auto stub = server.NewStub();
  TestStream fresh(*stub, kWriterToken);
  ASSERT_TRUE(fresh.Attach(session.session_id(), 99));
  ASSERT_TRUE(fresh.WaitUntil([](const auto& r) { return !r.empty(); }));
  const v1::StreamResponse attached = fresh.Received()[0];
  ASSERT_TRUE(attached.has_attached());
  EXPECT_TRUE(attached.attached().took_over());
  EXPECT_EQ(attached.attached().next_sequence(), 100);
  const grpc::Status old = stale.Finish();
  EXPECT_EQ(old.error_code(), grpc::StatusCode::ABORTED) << old.error_message();
  ASSERT_TRUE(fresh.Send(run.Batch(100, 200, 100)));
  EXPECT_TRUE(fresh.WaitProcessed(199));
}

TEST(SampleStreamTest, AClientThatStopsReadingIsHeldBackNotBufferedWithoutEnd) {
  const ReferenceRun& run = ReferenceRun::Get();
  ServiceOptions options;
  options.max_stream_queue = 8;
  TestServer server({}, {}, options);
  const v1::Session session = server.CreateReference("backpressure");
  TestStream stream(server.stub(), kWriterToken, /*read=*/false);
  ASSERT_TRUE(stream.Attach(session.session_id()));
  // The writer sends the whole run from a thread: its writes block once flow control pushes back.
  std::atomic<int64_t> written{0};
  std::thread writer([&] {
    for (int64_t begin = 0; begin < run.recording.size(); begin += 1000) {
      if (!stream.Send(run.Batch(begin, begin + 1000, begin))) return;
      written += 1000;
    }
  });
  auto processed = [&] {
    v1::GetSessionRequest get;
    get.set_session_id(session.session_id());
    v1::Session now;
    EXPECT_TRUE(server.stub().GetSession(TestServer::Context(kViewerToken).get(), get, &now).ok());
    return now.counts().samples_processed();
  };
  // Wait until processing stalls: the same count twice, 300 ms apart.
  int64_t before = -1, after = processed();
  for (int i = 0; i < 100 && before != after; ++i) {
    absl::SleepFor(absl::Milliseconds(300));
    before = after;
    after = processed();
  }
  EXPECT_EQ(before, after) << "processing never stalled";
  EXPECT_LT(after, run.recording.size()) << "the server buffered the whole run for a client that does not read";
  // Reading again lets everything through, nothing lost.
  stream.StartReading();
  writer.join();
  EXPECT_EQ(written.load(), run.recording.size());
  ASSERT_TRUE(stream.WaitProcessed(run.recording.size() - 1));
  const auto rows = TestStream::OutputsBySequence(stream.Received(), session.detectors_size());
  EXPECT_EQ(static_cast<int64_t>(rows.size()), run.recording.size());
}

TEST(SampleStreamTest, ArmingFromTheStreamAppliesFromTheNextSample) {
  const ReferenceRun& run = ReferenceRun::Get();
  TestServer server;
  v1::CreateSessionRequest request;
  request.set_run_id("arming");
  *request.mutable_config() = run.config;
  request.mutable_config()->set_run_id("arming");
  request.mutable_config()->clear_arming();  // armed from the start
  v1::CreateSessionResponse created;
  ASSERT_TRUE(server.stub().CreateSession(TestServer::Context(kWriterToken).get(), request, &created).ok());
  TestStream stream(server.stub(), kWriterToken);
  ASSERT_TRUE(stream.Attach(created.session().session_id()));
  for (int64_t begin = 0; begin < 20'000; begin += 5'000) {
    ASSERT_TRUE(stream.Send(run.Batch(begin, begin + 5'000, begin)));
  }
  v1::StreamRequest disarm;
  disarm.mutable_arm()->set_armed(false);
  ASSERT_TRUE(stream.Write(disarm));
  ASSERT_TRUE(stream.Send(run.Batch(20'000, 25'000, 20'000)));  // at most max_batch_samples
  v1::StreamRequest arm;
  arm.mutable_arm()->set_armed(true);
  ASSERT_TRUE(stream.Write(arm));
  ASSERT_TRUE(stream.Send(run.Batch(25'000, 30'000, 25'000)));
  ASSERT_TRUE(stream.WaitProcessed(29'999));
  int controls = 0;
  for (const auto& r : stream.Received()) {
    if (!r.has_control()) continue;
    EXPECT_TRUE(r.control().ok()) << r.control().message();
    EXPECT_EQ(r.control().applied_from_sequence(), controls == 0 ? 20'000 : 25'000);
    ++controls;
  }
  EXPECT_EQ(controls, 2);
  ReferenceRun copy = run;
  copy.config.clear_arming();
  const ReferenceRun::Offline offline = copy.RunOffline(30'000, {{20'000, false}, {25'000, true}});
  const auto rows = TestStream::OutputsBySequence(stream.Received(), offline.detectors);
  ExpectEqualsOffline(rows, offline, 30'000);
  EXPECT_EQ(rows.at(20'000)[0].state, DetectorState::kDisarmed);
  EXPECT_NE(rows.at(19'999)[0].state, DetectorState::kDisarmed);
}

TEST(SampleStreamTest, TheSampleRateQuotaHoldsTheStreamBackAndDropsNothing) {
  const ReferenceRun& run = ReferenceRun::Get();
  server::QuotaDefaults quotas;
  quotas.max_samples_per_second = 4000;  // the run declares 1000 Hz, so create passes
  quotas.burst_s = 0.25;                 // 1000 samples of burst
  TestServer server({}, {}, {}, quotas);
  const v1::Session session = server.CreateReference("throttled");
  TestStream stream(server.stub(), kWriterToken);
  ASSERT_TRUE(stream.Attach(session.session_id()));
  const int64_t n = 6'000;  // 5000 samples over the burst: held back for about 1.25 s
  for (int64_t begin = 0; begin < n; begin += 500) ASSERT_TRUE(stream.Send(run.Batch(begin, begin + 500, begin)));
  ASSERT_TRUE(stream.WaitProcessed(n - 1));
  bool throttled = false;
  for (const auto& r : stream.Received()) {
    if (r.has_notice() && r.notice().kind() == v1::Notice::KIND_THROTTLED) {
      throttled = true;
      EXPECT_TRUE(absl::StrContains(r.notice().message(), "4000")) << r.notice().message();
    }
    EXPECT_FALSE(r.has_rejected()) << r.DebugString();
  }
  EXPECT_TRUE(throttled);
  ExpectEqualsOffline(TestStream::OutputsBySequence(stream.Received(), session.detectors_size()), run.RunOffline(n), n);
}

}  // namespace
}  // namespace hotfire::service::testing
