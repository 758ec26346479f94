#include "hotfire/server/session.h"

#include <openssl/evp.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <memory>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/time.h"
#include "gmock/gmock.h"
#include "google/protobuf/io/coded_stream.h"
#include "google/protobuf/io/zero_copy_stream_impl_lite.h"
#include "google/protobuf/util/json_util.h"
#include "gtest/gtest.h"
#include "support/proto_bytes.h"
#include "hotfire/formats/outputs_proto.h"
#include "hotfire/formats/recording_csv.h"
#include "hotfire/formats/run_config_proto.h"
#include "hotfire/run_length.h"
#include "hotfire/run_monitor.h"
#include "hotfire/server/proto_time.h"

namespace hotfire::server {
namespace {

using ::testing::HasSubstr;

const absl::Time kNow = absl::FromUnixSeconds(1'700'000'000);

// ---------------------------------------------------------------------------------------------
// Fixtures: the reference run and fake sinks.

struct Reference {
  v1::RunConfig config;
  Recording recording;
};

const Reference& Ref() {
  static const Reference* reference = [] {
    auto* r = new Reference;
    std::ifstream in(std::string(HOTFIRE_SOURCE_DIR) + "/configs/reference_run.json");
    std::stringstream text;
    text << in.rdbuf();
    const auto status = google::protobuf::util::JsonStringToMessage(text.str(), &r->config);
    EXPECT_TRUE(status.ok()) << status.ToString();
    absl::StatusOr<Recording> recording =
        formats::ReadRecordingCsv(std::string(HOTFIRE_SOURCE_DIR) + "/tests/data/reference_run/recording.csv");
    EXPECT_TRUE(recording.ok()) << recording.status();
    r->recording = *std::move(recording);
    return r;
  }();
  return *reference;
}

Recording Slice(const Recording& recording, int64_t begin, int64_t end) {
  Recording out;
  out.channel_names = recording.channel_names;
  out.time_ns.assign(recording.time_ns.begin() + begin, recording.time_ns.begin() + end);
  for (const auto& column : recording.columns) out.columns.emplace_back(column.begin() + begin, column.begin() + end);
  return out;
}

// The recording without samples [begin, end).
Recording Without(const Recording& recording, int64_t begin, int64_t end) {
  Recording out = Slice(recording, 0, begin);
  const Recording tail = Slice(recording, end, recording.size());
  out.time_ns.insert(out.time_ns.end(), tail.time_ns.begin(), tail.time_ns.end());
  for (size_t c = 0; c < out.columns.size(); ++c) {
    out.columns[c].insert(out.columns[c].end(), tail.columns[c].begin(), tail.columns[c].end());
  }
  return out;
}

struct Offline {
  std::vector<DetectorOutput> rows;  // row-major, samples * detectors
  std::vector<AlarmEvent> events;    // while stepping
  std::vector<AlarmEvent> finish;    // from Finish
  int detectors = 0;
};

// The offline tool's way: one RunMonitor over the whole recording (channels in configuration
// order, as `hotfire detect` maps them).
Offline RunOffline(const v1::RunConfig& config, const Recording& recording) {
  absl::StatusOr<RunConfig> core = formats::RunConfigFromProto(config);
  EXPECT_TRUE(core.ok()) << core.status();
  absl::StatusOr<RunMonitor> monitor = RunMonitor::Create(*core);
  EXPECT_TRUE(monitor.ok()) << monitor.status();
  std::vector<std::span<const double>> columns;
  for (const ChannelConfig& channel : core->channels) {
    columns.emplace_back(recording.columns[recording.ChannelIndex(channel.name)]);
  }
  Offline offline;
  offline.detectors = monitor->detector_count();
  monitor->StepBatch(recording.time_ns, columns, &offline.rows, &offline.events);
  monitor->Finish(&offline.finish);
  return offline;
}

const Offline& ReferenceOffline() {
  static const Offline* offline = new Offline(RunOffline(Ref().config, Ref().recording));
  return *offline;
}

class FakeStream : public StreamSink {
 public:
  void Send(v1::StreamResponse response) override { messages.push_back(std::move(response)); }
  void End(absl::Status status) override { ended = std::move(status); }
  std::vector<v1::StreamResponse> messages;
  std::optional<absl::Status> ended;
};

class FakeWatch : public WatchSink {
 public:
  explicit FakeWatch(bool drains = true) : drains_(drains) {}
  void Send(v1::WatchResponse response) override { messages.push_back(std::move(response)); }
  // A draining watcher's queue is always empty; a stuck one holds everything it was sent.
  size_t Queued() const override { return drains_ ? 0 : messages.size(); }
  void End(absl::Status status) override { ended = std::move(status); }
  std::vector<v1::WatchResponse> messages;
  std::optional<absl::Status> ended;

 private:
  bool drains_;
};

v1::CreateSessionRequest ReferenceRequest(const std::string& run_id = "reference_run") {
  v1::CreateSessionRequest request;
  request.set_run_id(run_id);
  request.mutable_record()->set_bench("mascotte");
  request.mutable_record()->set_operator_name("test");
  *request.mutable_config() = Ref().config;
  return request;
}

std::unique_ptr<Session> NewSession(const SessionLimits& limits = {},
                                    const v1::CreateSessionRequest& request = ReferenceRequest()) {
  absl::StatusOr<std::unique_ptr<Session>> session = Session::Create("s-1", "tenant", request, limits, kNow);
  EXPECT_TRUE(session.ok()) << session.status();
  return session.ok() ? *std::move(session) : nullptr;
}

// Samples [first, first + count) of the recording, columns in the given channel order.
v1::SampleBatch MakeBatch(const Recording& recording, int64_t first, int64_t count, int64_t sequence = -1) {
  v1::SampleBatch batch;
  batch.set_first_sequence(sequence < 0 ? first : sequence);
  batch.mutable_t_ns()->Add(recording.time_ns.begin() + first, recording.time_ns.begin() + first + count);
  for (const v1::Channel& channel : Ref().config.channels()) {
    v1::Column* column = batch.add_columns();
    column->set_channel(channel.name());
    const auto& values = recording.columns[recording.ChannelIndex(channel.name())];
    column->mutable_values()->Add(values.begin() + first, values.begin() + first + count);
  }
  return batch;
}

v1::Attach AttachFresh(v1::OutputMode mode = v1::OUTPUT_MODE_EVERY_SAMPLE) {
  v1::Attach attach;
  attach.set_session_id("s-1");
  attach.set_has_received_outputs(true);
  attach.set_received_outputs_through(-1);
  attach.set_mode(mode);
  attach.set_client("test");
  return attach;
}

uint64_t MustAttach(Session& session, const v1::Attach& attach, StreamSink* sink) {
  absl::StatusOr<uint64_t> id = session.Attach(attach, sink, Caller{"tenant", "bench", "r1"}, kNow);
  EXPECT_TRUE(id.ok()) << id.status();
  return id.ok() ? *id : 0;
}

// Every Outputs message, unpacked, in order: the sequence of each sample and its rows.
struct Received {
  std::vector<int64_t> sequences;
  std::vector<int64_t> t_ns;
  std::vector<DetectorOutput> rows;
};

Received CollectOutputs(const std::vector<v1::StreamResponse>& messages, int detectors) {
  Received received;
  for (const v1::StreamResponse& m : messages) {
    if (!m.has_outputs()) continue;
    absl::StatusOr<std::vector<DetectorOutput>> rows = formats::OutputsFromProto(m.outputs(), detectors);
    EXPECT_TRUE(rows.ok()) << rows.status();
    for (int i = 0; i < m.outputs().t_ns_size(); ++i) {
      received.sequences.push_back(m.outputs().first_sequence() + i);
      received.t_ns.push_back(m.outputs().t_ns(i));
    }
    received.rows.insert(received.rows.end(), rows->begin(), rows->end());
  }
  return received;
}

std::vector<v1::AlarmEvent> CollectEvents(const std::vector<v1::StreamResponse>& messages) {
  std::vector<v1::AlarmEvent> events;
  for (const v1::StreamResponse& m : messages) {
    if (m.has_event()) events.push_back(m.event());
  }
  return events;
}

bool SameBits(double a, double b) { return std::bit_cast<uint64_t>(a) == std::bit_cast<uint64_t>(b); }

::testing::AssertionResult SameOutput(const DetectorOutput& a, const DetectorOutput& b) {
  if (SameBits(a.residual, b.residual) && SameBits(a.delta, b.delta) && SameBits(a.s1, b.s1) &&
      SameBits(a.s2, b.s2) && a.flag_s1 == b.flag_s1 && a.flag_s2 == b.flag_s2 &&
      a.delta_at_floor == b.delta_at_floor && a.state == b.state && a.input_fault == b.input_fault &&
      SameBits(a.estimate, b.estimate) && SameBits(a.nis, b.nis) && SameBits(a.covariance, b.covariance)) {
    return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure() << "residual " << a.residual << " vs " << b.residual << ", delta " << a.delta
                                       << " vs " << b.delta << ", s1 " << a.s1 << " vs " << b.s1 << ", state "
                                       << static_cast<int>(a.state) << " vs " << static_cast<int>(b.state);
}

// The received rows of samples 0..n-1 equal `expected` bit for bit (stops at the first difference).
void ExpectRowsEqual(const std::vector<DetectorOutput>& expected, const std::vector<DetectorOutput>& actual) {
  ASSERT_EQ(expected.size(), actual.size());
  for (size_t i = 0; i < expected.size(); ++i) {
    ASSERT_TRUE(SameOutput(expected[i], actual[i])) << "row " << i;
  }
}

void ExpectEngineEventsEqual(const std::vector<AlarmEvent>& expected, const std::vector<v1::AlarmEvent>& actual,
                             uint64_t first_id) {
  ASSERT_EQ(expected.size(), actual.size());
  for (size_t i = 0; i < expected.size(); ++i) {
    const AlarmEvent& e = expected[i];
    const v1::AlarmEvent& a = actual[i];
    EXPECT_EQ(a.id(), first_id + i);
    EXPECT_EQ(a.kind(), e.kind == AlarmEvent::Kind::kRaised ? v1::AlarmEvent::KIND_RAISED : v1::AlarmEvent::KIND_CLEARED);
    EXPECT_EQ(a.detector(), e.detector);
    EXPECT_EQ(a.direction(),
              e.direction == FlagDirection::kS1 ? v1::AlarmEvent::DIRECTION_S1 : v1::AlarmEvent::DIRECTION_S2);
    EXPECT_EQ(a.start_ns(), e.start_ns);
    EXPECT_EQ(a.end_ns(), e.end_ns);
    EXPECT_EQ(a.decided_ns(), e.decided_ns);
  }
}

int64_t AckedThrough(const std::vector<v1::StreamResponse>& messages) {
  for (auto it = messages.rbegin(); it != messages.rend(); ++it) {
    if (it->has_ack()) return it->ack().processed_through();
  }
  return -2;
}

std::vector<int64_t> BatchSizes(int64_t total, int64_t size, uint32_t seed) {
  std::vector<int64_t> sizes;
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int64_t> random_size(1, 2500);
  for (int64_t done = 0; done < total;) {
    const int64_t n = std::min(total - done, size > 0 ? size : random_size(rng));
    sizes.push_back(n);
    done += n;
  }
  return sizes;
}

// ---------------------------------------------------------------------------------------------
// Outputs through the session equal the offline run, whatever the batch sizes.

class BatchSizeTest : public ::testing::TestWithParam<int64_t> {};

TEST_P(BatchSizeTest, OutputsAndEventsEqualTheOfflineRunBitForBit) {
  const Recording& recording = Ref().recording;
  const Offline& offline = ReferenceOffline();
  SessionLimits limits;
  limits.max_samples_per_output_message = 600;  // splits the larger batches
  std::unique_ptr<Session> session = NewSession(limits);
  FakeStream stream;
  const uint64_t attachment = MustAttach(*session, AttachFresh(), &stream);
  int64_t done = 0;
  for (int64_t n : BatchSizes(recording.size(), GetParam(), 7)) {
    ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(recording, done, n), kNow).ok());
    done += n;
    ASSERT_EQ(AckedThrough(stream.messages), done - 1);
  }
  const Received received = CollectOutputs(stream.messages, offline.detectors);
  for (size_t i = 0; i < received.sequences.size(); ++i) ASSERT_EQ(received.sequences[i], static_cast<int64_t>(i));
  for (const v1::StreamResponse& m : stream.messages) {
    if (m.has_outputs()) {
      ASSERT_LE(m.outputs().t_ns_size(), 600);
    }
  }
  ExpectRowsEqual(offline.rows, received.rows);
  ASSERT_FALSE(offline.events.empty()) << "the reference run has alarm episodes";
  const std::vector<v1::AlarmEvent> events = CollectEvents(stream.messages);
  ExpectEngineEventsEqual(offline.events, events, 1);
  for (const v1::AlarmEvent& e : events) {
    EXPECT_EQ(recording.time_ns[e.decided_sequence()], e.decided_ns()) << "event " << e.id();
    EXPECT_EQ(e.detector_name(), Ref().config.detectors(e.detector()).name());
    if (e.kind() == v1::AlarmEvent::KIND_CLEARED) {
      // The episode's RAISED event: same detector and direction, same start.
      ASSERT_GE(e.episode_event_id(), 1u);
      const v1::AlarmEvent& raised = events[e.episode_event_id() - 1];
      EXPECT_EQ(raised.kind(), v1::AlarmEvent::KIND_RAISED);
      EXPECT_EQ(raised.detector(), e.detector());
      EXPECT_EQ(raised.direction(), e.direction());
      EXPECT_EQ(raised.start_ns(), e.start_ns());
    }
  }
  stream.messages.clear();
  const v1::RunSummary summary = session->Close(v1::SESSION_STATE_CLOSED, "done", kNow);
  ExpectEngineEventsEqual(offline.finish, CollectEvents(stream.messages), offline.events.size() + 1);
  EXPECT_EQ(summary.session().counts().samples_processed(), recording.size());
  EXPECT_EQ(summary.session().open_alarms(), 0);
  EXPECT_EQ(summary.first_t_ns(), recording.time_ns.front());
  EXPECT_EQ(summary.last_t_ns(), recording.time_ns.back());
}

INSTANTIATE_TEST_SUITE_P(Sizes, BatchSizeTest, ::testing::Values(1, 7, 100, 1000, 0),
                         [](const auto& info) { return info.param == 0 ? std::string("Random") : absl::StrCat(info.param); });

// The flag/state changes computed naively from the offline outputs.
std::vector<v1::DetectorChange> NaiveChanges(const std::vector<DetectorOutput>& rows, int detectors,
                                             const std::vector<int64_t>& t_ns) {
  std::vector<v1::DetectorChange> changes;
  const int64_t n = static_cast<int64_t>(rows.size()) / detectors;
  for (int64_t i = 0; i < n; ++i) {
    for (int d = 0; d < detectors; ++d) {
      const DetectorOutput& now = rows[i * detectors + d];
      if (i > 0) {
        const DetectorOutput& before = rows[(i - 1) * detectors + d];
        if (formats::FlagBits(now) == formats::FlagBits(before) && now.state == before.state) continue;
      }
      v1::DetectorChange& c = changes.emplace_back();
      c.set_sequence(i);
      c.set_t_ns(t_ns[i]);
      c.set_detector(d);
      c.set_flags(formats::FlagBits(now));
      c.set_state(formats::DetectorStateToProto(now.state));
    }
  }
  return changes;
}

void ExpectChangesEqual(const std::vector<v1::DetectorChange>& expected, const std::vector<v1::DetectorChange>& actual) {
  ASSERT_EQ(expected.size(), actual.size());
  for (size_t i = 0; i < expected.size(); ++i) {
    ASSERT_EQ(expected[i].SerializeAsString(), actual[i].SerializeAsString())
        << "change " << i << ": " << expected[i].ShortDebugString() << " vs " << actual[i].ShortDebugString();
  }
}

TEST_P(BatchSizeTest, ChangesModeReportsExactlyTheNaiveChanges) {
  const Recording& recording = Ref().recording;
  const Offline& offline = ReferenceOffline();
  std::unique_ptr<Session> session = NewSession();
  FakeStream stream;
  const uint64_t attachment = MustAttach(*session, AttachFresh(v1::OUTPUT_MODE_CHANGES), &stream);
  int64_t done = 0;
  for (int64_t n : BatchSizes(recording.size(), GetParam(), 11)) {
    ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(recording, done, n), kNow).ok());
    done += n;
  }
  std::vector<v1::DetectorChange> changes;
  int64_t covered = 0;
  for (const v1::StreamResponse& m : stream.messages) {
    ASSERT_FALSE(m.has_outputs());
    if (!m.has_changes()) continue;
    EXPECT_EQ(m.changes().first_sequence(), covered);
    covered = m.changes().last_sequence() + 1;
    changes.insert(changes.end(), m.changes().changes().begin(), m.changes().changes().end());
  }
  EXPECT_EQ(covered, recording.size());
  const std::vector<v1::DetectorChange> expected = NaiveChanges(offline.rows, offline.detectors, recording.time_ns);
  EXPECT_GT(expected.size(), static_cast<size_t>(offline.detectors)) << "flags change in the reference run";
  ExpectChangesEqual(expected, changes);
}

// ---------------------------------------------------------------------------------------------
// Rejections

const v1::BatchRejected* LastRejection(const std::vector<v1::StreamResponse>& messages) {
  for (auto it = messages.rbegin(); it != messages.rend(); ++it) {
    if (it->has_rejected()) return &it->rejected();
  }
  return nullptr;
}

TEST(SessionRejectionTest, EmptyBatchIsRejectedWithoutConsumingAnything) {
  std::unique_ptr<Session> session = NewSession();
  FakeStream stream;
  const uint64_t attachment = MustAttach(*session, AttachFresh(), &stream);
  v1::SampleBatch batch;
  batch.set_first_sequence(0);
  ASSERT_TRUE(session->ProcessBatch(attachment, batch, kNow).ok());
  const v1::BatchRejected* rejected = LastRejection(stream.messages);
  ASSERT_NE(rejected, nullptr);
  EXPECT_EQ(rejected->reason(), v1::BatchRejected::REASON_EMPTY);
  EXPECT_FALSE(rejected->consumed());
  EXPECT_EQ(rejected->next_sequence(), 0);
  EXPECT_EQ(session->Snapshot().counts().batches_rejected(), 1);
}

TEST(SessionRejectionTest, TooLargeBatchNamesTheLimitAndIsNotConsumed) {
  SessionLimits limits;
  limits.max_batch_samples = 50;
  std::unique_ptr<Session> session = NewSession(limits);
  FakeStream stream;
  const uint64_t attachment = MustAttach(*session, AttachFresh(), &stream);
  ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(Ref().recording, 0, 51), kNow).ok());
  const v1::BatchRejected* rejected = LastRejection(stream.messages);
  ASSERT_NE(rejected, nullptr);
  EXPECT_EQ(rejected->reason(), v1::BatchRejected::REASON_TOO_LARGE);
  EXPECT_FALSE(rejected->consumed());
  EXPECT_EQ(rejected->next_sequence(), 0);
  EXPECT_EQ(rejected->samples(), 51);
  EXPECT_THAT(rejected->message(), HasSubstr("51 samples exceeds the limit of 50 (max_batch_samples)"));
}

TEST(SessionRejectionTest, SequenceGapNamesTheExpectedSequence) {
  std::unique_ptr<Session> session = NewSession();
  FakeStream stream;
  const uint64_t attachment = MustAttach(*session, AttachFresh(), &stream);
  ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(Ref().recording, 0, 10), kNow).ok());
  ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(Ref().recording, 15, 5), kNow).ok());
  const v1::BatchRejected* rejected = LastRejection(stream.messages);
  ASSERT_NE(rejected, nullptr);
  EXPECT_EQ(rejected->reason(), v1::BatchRejected::REASON_SEQUENCE_GAP);
  EXPECT_FALSE(rejected->consumed());
  EXPECT_EQ(rejected->next_sequence(), 10);
  EXPECT_EQ(rejected->first_sequence(), 15);
  EXPECT_EQ(rejected->message(), "expected sequence 10, got 15");
  EXPECT_EQ(session->Snapshot().next_sequence(), 10);
}

struct StructureCase {
  std::string name;
  v1::BatchRejected::Reason reason;
  std::string message_part;
  void (*mutate)(v1::SampleBatch*);
};

class StructureRejectionTest : public ::testing::TestWithParam<StructureCase> {};

// A malformed batch in the middle of the run: its new sequence numbers are consumed, the
// detectors never see it, and every later output equals the offline run on the recording
// without those samples.
TEST_P(StructureRejectionTest, ConsumesTheNewSamplesAndLeavesLaterOutputsAsOffline) {
  const Recording recording = Slice(Ref().recording, 0, 3000);
  std::unique_ptr<Session> session = NewSession();
  FakeStream stream;
  const uint64_t attachment = MustAttach(*session, AttachFresh(), &stream);
  ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(recording, 0, 1000), kNow).ok());
  // Resent overlap [900, 1000) plus new [1000, 1200), malformed.
  v1::SampleBatch bad = MakeBatch(recording, 900, 300);
  GetParam().mutate(&bad);
  ASSERT_TRUE(session->ProcessBatch(attachment, bad, kNow).ok());
  const v1::BatchRejected* rejected = LastRejection(stream.messages);
  ASSERT_NE(rejected, nullptr);
  EXPECT_EQ(rejected->reason(), GetParam().reason);
  EXPECT_THAT(rejected->message(), HasSubstr(GetParam().message_part));
  EXPECT_TRUE(rejected->consumed());
  EXPECT_EQ(rejected->next_sequence(), 1200);
  EXPECT_EQ(rejected->first_sequence(), 900);
  EXPECT_EQ(rejected->samples(), 300);
  const v1::Session snapshot = session->Snapshot();
  EXPECT_EQ(snapshot.counts().samples_rejected(), 200);
  EXPECT_EQ(snapshot.counts().samples_processed(), 1000);
  ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(recording, 1200, 1800), kNow).ok());

  const Offline offline = RunOffline(Ref().config, Without(recording, 1000, 1200));
  const Received received = CollectOutputs(stream.messages, offline.detectors);
  ASSERT_EQ(received.sequences.size(), 2800u);
  EXPECT_EQ(received.sequences[999], 999);
  EXPECT_EQ(received.sequences[1000], 1200);  // 1000..1199 were consumed by the rejection
  ExpectRowsEqual(offline.rows, received.rows);
  EXPECT_EQ(AckedThrough(stream.messages), 2999);
}

INSTANTIATE_TEST_SUITE_P(
    Reasons, StructureRejectionTest,
    ::testing::Values(
        StructureCase{"UnknownChannel", v1::BatchRejected::REASON_UNKNOWN_CHANNEL,
                      "columns[5]: 'vibration' is not a channel of the run",
                      [](v1::SampleBatch* b) {
                        v1::Column* c = b->add_columns();
                        c->set_channel("vibration");
                        c->mutable_values()->Resize(b->t_ns_size(), 0.0);
                      }},
        StructureCase{"MissingChannel", v1::BatchRejected::REASON_MISSING_CHANNEL,
                      "channel 'q' (channels[2]) has no column",
                      [](v1::SampleBatch* b) { b->mutable_columns()->DeleteSubrange(2, 1); }},
        StructureCase{"DuplicateChannel", v1::BatchRejected::REASON_DUPLICATE_CHANNEL,
                      "columns[5]: channel 'p_in' already in columns[0]",
                      [](v1::SampleBatch* b) { *b->add_columns() = b->columns(0); }},
        StructureCase{"Ragged", v1::BatchRejected::REASON_RAGGED, "columns[1] ('p_out'): 299 values, t_ns has 300",
                      [](v1::SampleBatch* b) { b->mutable_columns(1)->mutable_values()->RemoveLast(); }}),
    [](const auto& info) { return info.param.name; });

TEST(SessionDuplicateTest, ResentAndOverlappingBatchesAreNotProcessedTwice) {
  const Recording recording = Slice(Ref().recording, 0, 4000);
  std::unique_ptr<Session> session = NewSession();
  FakeStream stream;
  const uint64_t attachment = MustAttach(*session, AttachFresh(), &stream);
  ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(recording, 0, 1000), kNow).ok());
  // The same batch again: only an acknowledgement.
  const size_t before = stream.messages.size();
  ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(recording, 0, 1000), kNow).ok());
  ASSERT_EQ(stream.messages.size(), before + 1);
  EXPECT_TRUE(stream.messages.back().has_ack());
  EXPECT_EQ(stream.messages.back().ack().processed_through(), 999);
  // Overlapping: 500 old, 1500 new.
  ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(recording, 500, 2000), kNow).ok());
  ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(recording, 2500, 1500), kNow).ok());
  const v1::Session snapshot = session->Snapshot();
  EXPECT_EQ(snapshot.counts().duplicate_samples(), 1500);
  EXPECT_EQ(snapshot.counts().samples_processed(), 4000);
  const Offline offline = RunOffline(Ref().config, recording);
  const Received received = CollectOutputs(stream.messages, offline.detectors);
  for (size_t i = 0; i < received.sequences.size(); ++i) ASSERT_EQ(received.sequences[i], static_cast<int64_t>(i));
  ExpectRowsEqual(offline.rows, received.rows);
}

// ---------------------------------------------------------------------------------------------
// Resume and take-over

class ResumeTest : public ::testing::TestWithParam<uint32_t> {};

TEST_P(ResumeTest, ReplaysExactlyTheOutputsAndEventsAfterWhatTheClientHas) {
  const Recording& recording = Ref().recording;
  const Offline& offline = ReferenceOffline();
  std::mt19937 rng(GetParam());
  SessionLimits limits;
  limits.replay_buffer_samples = 30'000;  // resume points reach up to 20 000 samples back
  std::unique_ptr<Session> session = NewSession(limits);
  auto stream = std::make_unique<FakeStream>();
  uint64_t attachment = MustAttach(*session, AttachFresh(), stream.get());
  std::vector<v1::AlarmEvent> all_events;
  int64_t done = 0;
  while (done < recording.size()) {
    const int64_t n = std::min<int64_t>(recording.size() - done, std::uniform_int_distribution<int64_t>(1, 8000)(rng));
    ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(recording, done, n), kNow).ok());
    done += n;
    for (const v1::AlarmEvent& e : CollectEvents(stream->messages)) {
      if (all_events.empty() || e.id() > all_events.back().id()) all_events.push_back(e);
    }
    // The stream "breaks" with the client having received through some k still in the ring.
    const int64_t lowest = std::max<int64_t>(-1, done - 30'000);
    const int64_t k = std::uniform_int_distribution<int64_t>(lowest, done - 1)(rng);
    const uint64_t received_event =
        all_events.empty() ? 0 : std::uniform_int_distribution<uint64_t>(0, all_events.back().id())(rng);
    v1::Attach attach = AttachFresh();
    attach.set_received_outputs_through(k);
    attach.set_received_event_id(received_event);
    auto next = std::make_unique<FakeStream>();
    const uint64_t old_attachment = attachment;
    attachment = MustAttach(*session, attach, next.get());
    // Take-over: the old stream ends ABORTED, its attachment is refused.
    ASSERT_TRUE(stream->ended.has_value());
    EXPECT_EQ(stream->ended->code(), absl::StatusCode::kAborted);
    EXPECT_EQ(session->ProcessBatch(old_attachment, MakeBatch(recording, done, 1), kNow).code(),
              absl::StatusCode::kAborted);
    ASSERT_FALSE(next->messages.empty());
    ASSERT_TRUE(next->messages.front().has_attached());
    const v1::Attached& attached = next->messages.front().attached();
    EXPECT_TRUE(attached.resumed());
    EXPECT_TRUE(attached.took_over());
    EXPECT_EQ(attached.next_sequence(), done);
    EXPECT_EQ(attached.replayed_outputs_from(), k + 1);
    const Received replayed = CollectOutputs(next->messages, offline.detectors);
    ASSERT_EQ(static_cast<int64_t>(replayed.sequences.size()), done - (k + 1));
    for (size_t i = 0; i < replayed.sequences.size(); ++i) {
      ASSERT_EQ(replayed.sequences[i], k + 1 + static_cast<int64_t>(i));
      ASSERT_TRUE(SameOutput(offline.rows[(k + 1 + i) * offline.detectors + 0], replayed.rows[i * offline.detectors]));
    }
    const std::vector<v1::AlarmEvent> events = CollectEvents(next->messages);
    EXPECT_EQ(attached.replayed_events(), static_cast<int32_t>(events.size()));
    ASSERT_EQ(events.size(), all_events.empty() ? 0u : all_events.back().id() - received_event);
    for (size_t i = 0; i < events.size(); ++i) EXPECT_EQ(events[i].id(), received_event + 1 + i);
    EXPECT_TRUE(next->messages.back().has_ack());
    EXPECT_EQ(next->messages.back().ack().processed_through(), done - 1);
    stream = std::move(next);
  }
  const v1::Session snapshot = session->Snapshot();
  EXPECT_EQ(snapshot.counts().samples_processed(), recording.size());
  EXPECT_EQ(snapshot.counts().takeovers(), snapshot.counts().attaches() - 1);
  EXPECT_EQ(all_events.size(), offline.events.size());
}

INSTANTIATE_TEST_SUITE_P(Seeds, ResumeTest, ::testing::Values(1u, 2u, 3u));

TEST(SessionResumeTest, ChangesModeReplayEqualsTheNaiveChangesOfTheMissedRange) {
  const Recording recording = Slice(Ref().recording, 0, 12000);
  const Offline offline = RunOffline(Ref().config, recording);
  SessionLimits limits;
  limits.replay_buffer_samples = 5000;  // the replay starts right after a dropped sample
  std::unique_ptr<Session> session = NewSession(limits);
  FakeStream first;
  const uint64_t attachment = MustAttach(*session, AttachFresh(), &first);
  for (int64_t done = 0; done < recording.size(); done += 1000) {
    ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(recording, done, 1000), kNow).ok());
  }
  v1::Attach attach = AttachFresh(v1::OUTPUT_MODE_CHANGES);
  attach.set_received_outputs_through(6999);  // 7000..11999 held
  FakeStream second;
  MustAttach(*session, attach, &second);
  std::vector<v1::DetectorChange> replayed;
  for (const v1::StreamResponse& m : second.messages) {
    if (m.has_changes()) replayed.insert(replayed.end(), m.changes().changes().begin(), m.changes().changes().end());
  }
  std::vector<v1::DetectorChange> expected;
  for (const v1::DetectorChange& c : NaiveChanges(offline.rows, offline.detectors, recording.time_ns)) {
    if (c.sequence() >= 7000) expected.push_back(c);
  }
  ExpectChangesEqual(expected, replayed);
}

TEST(SessionResumeTest, OutputsPastTheReplayBufferAreOutOfRange) {
  SessionLimits limits;
  limits.replay_buffer_samples = 100;
  std::unique_ptr<Session> session = NewSession(limits);
  FakeStream stream;
  const uint64_t attachment = MustAttach(*session, AttachFresh(), &stream);
  ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(Ref().recording, 0, 250), kNow).ok());
  v1::Attach attach = AttachFresh();
  attach.set_received_outputs_through(148);  // needs 149; the ring holds 150..249
  FakeStream next;
  absl::StatusOr<uint64_t> id = session->Attach(attach, &next, Caller{}, kNow);
  EXPECT_EQ(id.status().code(), absl::StatusCode::kOutOfRange);
  EXPECT_EQ(id.status().message(),
            "outputs from sequence 149 are no longer held; the replay buffer holds 150..249 (limit "
            "replay_buffer_samples=100)");
  EXPECT_TRUE(next.messages.empty());
  EXPECT_FALSE(stream.ended.has_value()) << "a refused attach takes nothing over";
  attach.set_received_outputs_through(149);
  EXPECT_TRUE(session->Attach(attach, &next, Caller{}, kNow).ok());
  EXPECT_EQ(CollectOutputs(next.messages, 4).sequences.size(), 100u);
  // A client that says nothing wants everything from 0: no longer held either.
  v1::Attach nothing;
  nothing.set_session_id("s-1");
  EXPECT_EQ(session->Attach(nothing, &next, Caller{}, kNow).status().code(), absl::StatusCode::kOutOfRange);
}

TEST(SessionResumeTest, ClaimsBeyondWhatTheSessionProducedAreInvalidArgument) {
  std::unique_ptr<Session> session = NewSession();
  FakeStream stream;
  const uint64_t attachment = MustAttach(*session, AttachFresh(), &stream);
  ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(Ref().recording, 0, 10), kNow).ok());
  v1::Attach attach = AttachFresh();
  attach.set_received_outputs_through(10);
  FakeStream next;
  absl::StatusOr<uint64_t> id = session->Attach(attach, &next, Caller{}, kNow);
  EXPECT_EQ(id.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(id.status().message(), "client claims outputs through 10 but the session has processed through 9");
  attach.set_received_outputs_through(9);
  attach.set_received_event_id(1);
  id = session->Attach(attach, &next, Caller{}, kNow);
  EXPECT_EQ(id.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(id.status().message(), HasSubstr("events through id 1"));
  EXPECT_TRUE(next.messages.empty());
}

TEST(SessionResumeTest, FirstAttachSaysNotResumedAndReplaysNothing) {
  std::unique_ptr<Session> session = NewSession();
  FakeStream stream;
  MustAttach(*session, AttachFresh(), &stream);
  ASSERT_EQ(stream.messages.size(), 2u);
  ASSERT_TRUE(stream.messages[0].has_attached());
  EXPECT_FALSE(stream.messages[0].attached().resumed());
  EXPECT_FALSE(stream.messages[0].attached().took_over());
  EXPECT_EQ(stream.messages[0].attached().replayed_outputs_from(), 0);
  EXPECT_TRUE(stream.messages[0].attached().session().attached());
  EXPECT_EQ(stream.messages[1].ack().processed_through(), -1);
}

TEST(SessionResumeTest, DetachedStreamIsNotTakenOverAndItsAttachmentIsAborted) {
  std::unique_ptr<Session> session = NewSession();
  FakeStream stream;
  const uint64_t attachment = MustAttach(*session, AttachFresh(), &stream);
  session->Detach(attachment);
  EXPECT_FALSE(session->Snapshot().attached());
  EXPECT_EQ(session->ProcessBatch(attachment, MakeBatch(Ref().recording, 0, 1), kNow).code(),
            absl::StatusCode::kAborted);
  FakeStream next;
  MustAttach(*session, AttachFresh(), &next);
  EXPECT_TRUE(next.messages.front().attached().resumed());
  EXPECT_FALSE(next.messages.front().attached().took_over());
  EXPECT_FALSE(stream.ended.has_value());
  EXPECT_EQ(session->Snapshot().counts().takeovers(), 0);
}

// ---------------------------------------------------------------------------------------------
// Arming

const v1::ControlResult* LastControl(const std::vector<v1::StreamResponse>& messages) {
  for (auto it = messages.rbegin(); it != messages.rend(); ++it) {
    if (it->has_control()) return &it->control();
  }
  return nullptr;
}

TEST(SessionArmTest, UnknownDetectorIsAnsweredNotOkAndTheStreamStaysUp) {
  std::unique_ptr<Session> session = NewSession();
  FakeStream stream;
  const uint64_t attachment = MustAttach(*session, AttachFresh(), &stream);
  v1::Arm arm;
  arm.set_detector("nope");
  ASSERT_TRUE(session->ApplyArm(attachment, arm, Caller{}, kNow).ok());
  const v1::ControlResult* result = LastControl(stream.messages);
  ASSERT_NE(result, nullptr);
  EXPECT_FALSE(result->ok());
  EXPECT_EQ(result->message(), "unknown detector 'nope'");
  EXPECT_TRUE(session->Export("v").controls().empty());
}

TEST(SessionArmTest, DisarmAppliesFromTheNextSample) {
  const Recording recording = Slice(Ref().recording, 0, 8000);
  std::unique_ptr<Session> session = NewSession();
  FakeStream stream;
  const uint64_t attachment = MustAttach(*session, AttachFresh(), &stream);
  ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(recording, 0, 7000), kNow).ok());
  v1::Arm arm;
  arm.set_detector("p_out_redline");
  arm.set_armed(false);
  ASSERT_TRUE(session->ApplyArm(attachment, arm, Caller{}, kNow).ok());
  const v1::ControlResult* result = LastControl(stream.messages);
  ASSERT_NE(result, nullptr);
  EXPECT_TRUE(result->ok());
  EXPECT_EQ(result->applied_from_sequence(), 7000);
  ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(recording, 7000, 1000), kNow).ok());
  const Received received = CollectOutputs(stream.messages, 4);
  // The redline is detector 2: monitoring at 6999 (armed at 5.5 s), disarmed from 7000 on.
  EXPECT_EQ(received.rows[6999 * 4 + 2].state, DetectorState::kMonitoring);
  EXPECT_EQ(received.rows[7000 * 4 + 2].state, DetectorState::kDisarmed);
  EXPECT_EQ(received.rows[7000 * 4 + 0].state, DetectorState::kMonitoring) << "only the named detector";
}

struct EffectiveCase {
  uint32_t seed;
  int64_t clock_offset_ns;  // 0: the run's clock; 1.7e18: an epoch clock (seconds lose precision)
};

class EffectiveConfigTest : public ::testing::TestWithParam<EffectiveCase> {};

// The export's effective configuration, run offline on the samples the session processed,
// reproduces the live session's outputs and events, arms from the stream included.
TEST_P(EffectiveConfigTest, ReproducesTheLiveSessionsOutputsOffline) {
  Recording recording = Slice(Ref().recording, 0, 20000);
  for (int64_t& t : recording.time_ns) t += GetParam().clock_offset_ns;
  std::mt19937 rng(GetParam().seed);
  std::unique_ptr<Session> session = NewSession();
  FakeStream stream;
  const uint64_t attachment = MustAttach(*session, AttachFresh(), &stream);
  const std::vector<std::string> detectors = {"", "rls_c", "ekf_p_out", "p_out_redline", "p_out_cusum"};
  auto random_arm = [&] {
    v1::Arm arm;
    arm.set_detector(detectors[std::uniform_int_distribution<size_t>(0, detectors.size() - 1)(rng)]);
    arm.set_armed(std::bernoulli_distribution(0.5)(rng));
    ASSERT_TRUE(session->ApplyArm(attachment, arm, Caller{}, kNow).ok());
  };
  random_arm();  // before the first sample
  int64_t done = 0;
  while (done < recording.size()) {
    const int64_t n = std::min<int64_t>(recording.size() - done, std::uniform_int_distribution<int64_t>(1, 3000)(rng));
    ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(recording, done, n), kNow).ok());
    done += n;
    if (done == recording.size()) break;
    const int arms = std::uniform_int_distribution<int>(0, 2)(rng);
    for (int i = 0; i < arms; ++i) random_arm();
  }
  v1::Arm last;
  last.set_armed(false);
  ASSERT_TRUE(session->ApplyArm(attachment, last, Caller{}, kNow).ok());  // no sample after it: left out
  const v1::RunExport bundle = session->Export("test-build");
  EXPECT_EQ(bundle.build_version(), "test-build");
  const int live_arms = static_cast<int>(bundle.controls_size());
  ASSERT_GE(live_arms, 2);
  EXPECT_EQ(bundle.effective_config().arming_size(), Ref().config.arming_size() + live_arms - 1);
  EXPECT_EQ(bundle.effective_config_sha256().size(), 64u);
  EXPECT_NE(bundle.effective_config_sha256(), bundle.summary().session().config_sha256());

  const Offline offline = RunOffline(bundle.effective_config(), recording);
  const Received received = CollectOutputs(stream.messages, offline.detectors);
  ExpectRowsEqual(offline.rows, received.rows);
  ExpectEngineEventsEqual(offline.events, CollectEvents(stream.messages), 1);
  // And the arming really changed something: the plain configuration gives other outputs.
  const Offline plain = RunOffline(Ref().config, recording);
  bool differs = false;
  for (size_t i = 0; i < plain.rows.size() && !differs; ++i) differs = plain.rows[i].state != received.rows[i].state;
  EXPECT_TRUE(differs);
}

INSTANTIATE_TEST_SUITE_P(Seeds, EffectiveConfigTest,
                         ::testing::Values(EffectiveCase{1, 0}, EffectiveCase{2, 0}, EffectiveCase{3, 0},
                                           EffectiveCase{4, 0}, EffectiveCase{5, 1'700'000'000'000'000'000},
                                           EffectiveCase{6, 1'700'000'000'000'000'000}));

TEST(SessionArmTest, EffectiveConfigKeepsALiveArmBeforeAConfiguredCommandDueOnTheSameSample) {
  // The configuration arms everything at 5.5 s; a live disarm sent just before the sample at
  // 5.5 s is applied first, then the configured arm: the detectors end up armed.
  const Recording recording = Slice(Ref().recording, 0, 7000);
  std::unique_ptr<Session> session = NewSession();
  FakeStream stream;
  const uint64_t attachment = MustAttach(*session, AttachFresh(), &stream);
  ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(recording, 0, 5500), kNow).ok());
  v1::Arm arm;
  arm.set_armed(false);
  ASSERT_TRUE(session->ApplyArm(attachment, arm, Caller{}, kNow).ok());
  ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(recording, 5500, 1500), kNow).ok());
  const Offline offline = RunOffline(session->Export("v").effective_config(), recording);
  const Received received = CollectOutputs(stream.messages, offline.detectors);
  EXPECT_EQ(received.rows[5500 * 4 + 2].state, DetectorState::kMonitoring);
  ExpectRowsEqual(offline.rows, received.rows);
}

// ---------------------------------------------------------------------------------------------
// Acknowledgements

// A session that has processed the whole reference run (episodes raised and cleared).
struct RunThrough {
  std::unique_ptr<Session> session;
  FakeStream stream;
  uint64_t attachment = 0;
  std::vector<v1::AlarmEvent> events;
};

void ProcessAll(RunThrough* run, int64_t samples) {
  run->session = NewSession();
  run->attachment = MustAttach(*run->session, AttachFresh(v1::OUTPUT_MODE_CHANGES), &run->stream);
  for (int64_t done = 0; done < samples; done += 5000) {
    ASSERT_TRUE(run->session->ProcessBatch(run->attachment, MakeBatch(Ref().recording, done, std::min<int64_t>(5000, samples - done)), kNow).ok());
  }
  run->events = CollectEvents(run->stream.messages);
}

TEST(SessionAcknowledgeTest, StreamAcknowledgementAddsAnAcknowledgedEventForEveryone) {
  RunThrough run;
  ProcessAll(&run, Ref().recording.size());
  ASSERT_GE(run.events.size(), 2u);
  const v1::AlarmEvent raised = run.events[0];
  ASSERT_EQ(raised.kind(), v1::AlarmEvent::KIND_RAISED);
  FakeWatch watch;
  ASSERT_TRUE(run.session->AddWatcher(v1::WatchRequest(), &watch, kNow).ok());
  run.stream.messages.clear();
  v1::Acknowledge ack;
  ack.set_event_id(raised.id());
  ack.set_by("operator-1");
  ack.set_note("seen");
  ASSERT_TRUE(run.session->ApplyAcknowledge(run.attachment, ack, Caller{}, kNow).ok());
  ASSERT_EQ(run.stream.messages.size(), 2u);
  ASSERT_TRUE(run.stream.messages[0].has_control());
  EXPECT_TRUE(run.stream.messages[0].control().ok());
  ASSERT_TRUE(run.stream.messages[1].has_event());
  const v1::AlarmEvent& event = run.stream.messages[1].event();
  EXPECT_EQ(event.id(), run.events.back().id() + 1);
  EXPECT_EQ(event.kind(), v1::AlarmEvent::KIND_ACKNOWLEDGED);
  EXPECT_EQ(event.episode_event_id(), raised.id());
  EXPECT_EQ(event.detector(), raised.detector());
  EXPECT_EQ(event.direction(), raised.direction());
  EXPECT_EQ(event.flag(), raised.flag());
  EXPECT_EQ(event.start_ns(), raised.start_ns());
  EXPECT_EQ(event.acknowledged_by(), "operator-1");
  EXPECT_EQ(event.note(), "seen");
  ASSERT_FALSE(watch.messages.empty());
  ASSERT_TRUE(watch.messages.back().has_event());
  EXPECT_EQ(watch.messages.back().event().id(), event.id());
  // Out of band, again: allowed, another event, recorded.
  v1::Acknowledge again = ack;
  again.set_by("dashboard");
  absl::StatusOr<v1::AlarmEvent> second = run.session->Acknowledge(again, Caller{}, kNow);
  ASSERT_TRUE(second.ok()) << second.status();
  EXPECT_EQ(second->id(), event.id() + 1);
  EXPECT_EQ(second->acknowledged_by(), "dashboard");
  EXPECT_EQ(run.stream.messages.back().event().id(), second->id());
  EXPECT_EQ(run.session->Snapshot().counts().alarms_acknowledged(), 2);
  const v1::RunExport bundle = run.session->Export("v");
  ASSERT_EQ(bundle.controls_size(), 2);
  EXPECT_EQ(bundle.controls(1).acknowledge().by(), "dashboard");
  EXPECT_EQ(bundle.summary().alarms(bundle.summary().alarms_size() - 1).kind(), v1::AlarmEvent::KIND_ACKNOWLEDGED);
}

TEST(SessionAcknowledgeTest, BadAcknowledgementsGetSpecificCodes) {
  RunThrough run;
  ProcessAll(&run, Ref().recording.size());
  const auto cleared = std::find_if(run.events.begin(), run.events.end(),
                                    [](const v1::AlarmEvent& e) { return e.kind() == v1::AlarmEvent::KIND_CLEARED; });
  ASSERT_NE(cleared, run.events.end());
  v1::Acknowledge ack;
  ack.set_by("me");
  ack.set_event_id(run.events.back().id() + 10);
  EXPECT_EQ(run.session->Acknowledge(ack, Caller{}, kNow).status().code(), absl::StatusCode::kNotFound);
  ack.set_event_id(cleared->id());
  EXPECT_EQ(run.session->Acknowledge(ack, Caller{}, kNow).status().code(), absl::StatusCode::kInvalidArgument);
  ack.set_event_id(1);
  ack.set_by("");
  EXPECT_EQ(run.session->Acknowledge(ack, Caller{}, kNow).status().code(), absl::StatusCode::kInvalidArgument);
  ack.set_by(std::string(257, 'x'));
  absl::StatusOr<v1::AlarmEvent> result = run.session->Acknowledge(ack, Caller{}, kNow);
  EXPECT_EQ(result.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(result.status().message(), HasSubstr("max_string_length"));
  // On the stream: answered not ok, nothing else.
  run.stream.messages.clear();
  ack.set_by("me");
  ack.set_event_id(cleared->id());
  ASSERT_TRUE(run.session->ApplyAcknowledge(run.attachment, ack, Caller{}, kNow).ok());
  ASSERT_EQ(run.stream.messages.size(), 1u);
  EXPECT_FALSE(run.stream.messages[0].control().ok());
  EXPECT_THAT(run.stream.messages[0].control().message(), HasSubstr("not a RAISED event"));
  EXPECT_EQ(run.session->Snapshot().counts().alarms_acknowledged(), 0);
}

// ---------------------------------------------------------------------------------------------
// Close

TEST(SessionCloseTest, CloseFinishesEpisodesNotifiesEveryoneAndIsIdempotent) {
  const Offline& offline = ReferenceOffline();
  // Close in the middle of the first episode: after its RAISED, before its CLEARED.
  const AlarmEvent& raised = offline.events[0];
  const auto decided = std::find(Ref().recording.time_ns.begin(), Ref().recording.time_ns.end(), raised.decided_ns);
  const int64_t samples = (decided - Ref().recording.time_ns.begin()) + 1;
  RunThrough run;
  ProcessAll(&run, samples);
  ASSERT_EQ(run.events.size(), 1u) << "the first event, alone on its sample";
  FakeWatch watch;
  ASSERT_TRUE(run.session->AddWatcher(v1::WatchRequest(), &watch, kNow).ok());
  run.stream.messages.clear();
  EXPECT_EQ(run.session->Snapshot().open_alarms(), 1);

  const v1::RunSummary summary = run.session->Close(v1::SESSION_STATE_CLOSED, "end of test", kNow + absl::Seconds(5));
  // The stream: the episode's CLEARED, then the notice, then End(OK).
  ASSERT_EQ(run.stream.messages.size(), 2u);
  const v1::AlarmEvent& cleared = run.stream.messages[0].event();
  EXPECT_EQ(cleared.kind(), v1::AlarmEvent::KIND_CLEARED);
  EXPECT_EQ(cleared.episode_event_id(), 1u);
  EXPECT_EQ(cleared.end_ns(), raised.decided_ns);
  EXPECT_EQ(run.stream.messages[1].notice().kind(), v1::Notice::KIND_SESSION_CLOSED);
  ASSERT_TRUE(run.stream.ended.has_value());
  EXPECT_TRUE(run.stream.ended->ok());
  // The watcher: the event, a fresh Session (closed), the notice, End(OK).
  ASSERT_GE(watch.messages.size(), 3u);
  const v1::WatchResponse& session_message = watch.messages[watch.messages.size() - 2];
  ASSERT_TRUE(session_message.has_session());
  EXPECT_EQ(session_message.session().state(), v1::SESSION_STATE_CLOSED);
  EXPECT_EQ(watch.messages.back().notice().kind(), v1::WatchNotice::KIND_SESSION_CLOSED);
  ASSERT_TRUE(watch.ended.has_value());
  EXPECT_TRUE(watch.ended->ok());

  EXPECT_EQ(summary.session().state(), v1::SESSION_STATE_CLOSED);
  EXPECT_EQ(summary.close_reason(), "end of test");
  EXPECT_EQ(summary.alarms_size(), 2);
  EXPECT_EQ(summary.session().open_alarms(), 0);
  EXPECT_TRUE(summary.session().has_close_time());
  EXPECT_FALSE(run.session->open());
  EXPECT_EQ(run.session->close_time(), kNow + absl::Seconds(5));
  // Again: the same summary, nothing sent.
  const v1::RunSummary again = run.session->Close(v1::SESSION_STATE_EXPIRED, "other", kNow + absl::Seconds(9));
  EXPECT_EQ(again.SerializeAsString(), summary.SerializeAsString());
  EXPECT_EQ(run.stream.messages.size(), 2u);
  // Closed: nothing more is written.
  EXPECT_EQ(run.session->ProcessBatch(run.attachment, MakeBatch(Ref().recording, samples, 1), kNow).code(),
            absl::StatusCode::kFailedPrecondition);
  FakeStream late;
  absl::StatusOr<uint64_t> attach = run.session->Attach(AttachFresh(), &late, Caller{}, kNow);
  EXPECT_EQ(attach.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(attach.status().message(), "session s-1 is closed");
  v1::Arm arm;
  EXPECT_EQ(run.session->ApplyArm(run.attachment, arm, Caller{}, kNow).code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(run.session->AddWatcher(v1::WatchRequest(), &watch, kNow).status().code(),
            absl::StatusCode::kFailedPrecondition);
  // The detectors and buffers are gone; the export is still there.
  EXPECT_LT(run.session->ApproximateBytes(), 1u << 20);
  EXPECT_EQ(run.session->Export("v").summary().alarms_size(), 2);
}

TEST(SessionDrainingTest, DrainingNoticeGoesToTheStreamAndTheWatchers) {
  std::unique_ptr<Session> session = NewSession();
  FakeStream stream;
  MustAttach(*session, AttachFresh(), &stream);
  FakeWatch watch;
  ASSERT_TRUE(session->AddWatcher(v1::WatchRequest(), &watch, kNow).ok());
  session->NotifyDraining(kNow + absl::Minutes(2));
  EXPECT_EQ(stream.messages.back().notice().kind(), v1::Notice::KIND_DRAINING);
  EXPECT_EQ(stream.messages.back().notice().deadline().seconds(), absl::ToUnixSeconds(kNow + absl::Minutes(2)));
  EXPECT_EQ(watch.messages.back().notice().kind(), v1::WatchNotice::KIND_DRAINING);
}

// ---------------------------------------------------------------------------------------------
// Watchers

struct NaiveBucket {
  int64_t first_sequence = 0;
  int64_t t_start = 0;
  int64_t t_end = 0;
  int32_t samples = 0;
  std::vector<double> min, max;  // per detector: residual, delta, s1, s2
  std::vector<uint32_t> flags;
  std::vector<int> worst;
  std::vector<double> input_min, input_max;
};

int Rank(DetectorState s) {
  switch (s) {
    case DetectorState::kMonitoring: return 0;
    case DetectorState::kCalibrating: return 1;
    case DetectorState::kWarmingUp: return 2;
    case DetectorState::kDisarmed: return 3;
    case DetectorState::kInputInvalid: return 4;
  }
  return 4;
}

// Buckets [k L, (k+1) L) over samples [begin, end) of the offline run, min/max by plain loops.
std::vector<NaiveBucket> NaiveBuckets(const Offline& offline, const Recording& recording, int64_t begin, int64_t end,
                                      int64_t length) {
  std::vector<NaiveBucket> buckets;
  const int d_count = offline.detectors;
  for (int64_t i = begin; i < end;) {
    const int64_t bucket_end = std::min(end, (i / length + 1) * length);
    NaiveBucket b;
    b.first_sequence = i;
    b.t_start = recording.time_ns[i];
    b.t_end = recording.time_ns[bucket_end - 1];
    b.samples = static_cast<int32_t>(bucket_end - i);
    for (int d = 0; d < d_count; ++d) {
      uint32_t flags = 0;
      int worst = 0;
      for (int s = 0; s < 4; ++s) {
        double lo = NAN, hi = NAN;
        for (int64_t j = i; j < bucket_end; ++j) {
          const DetectorOutput& o = offline.rows[j * d_count + d];
          const double v = s == 0 ? o.residual : s == 1 ? o.delta : s == 2 ? o.s1 : o.s2;
          if (std::isnan(v)) continue;
          if (std::isnan(lo) || v < lo) lo = v;
          if (std::isnan(hi) || v > hi) hi = v;
          if (s == 0) {
            flags |= formats::FlagBits(o);
            worst = std::max(worst, Rank(o.state));
          }
        }
        b.min.push_back(lo);
        b.max.push_back(hi);
      }
      // flags and state over every sample (also those whose residual is NaN)
      flags = 0;
      worst = 0;
      for (int64_t j = i; j < bucket_end; ++j) {
        flags |= formats::FlagBits(offline.rows[j * d_count + d]);
        worst = std::max(worst, Rank(offline.rows[j * d_count + d].state));
      }
      b.flags.push_back(flags);
      b.worst.push_back(worst);
    }
    for (const v1::Channel& channel : Ref().config.channels()) {
      const auto& values = recording.columns[recording.ChannelIndex(channel.name())];
      double lo = values[i], hi = values[i];
      for (int64_t j = i; j < bucket_end; ++j) {
        lo = std::min(lo, values[j]);
        hi = std::max(hi, values[j]);
      }
      b.input_min.push_back(lo);
      b.input_max.push_back(hi);
    }
    buckets.push_back(b);
    i = bucket_end;
  }
  return buckets;
}

std::vector<NaiveBucket> ReceivedBuckets(const std::vector<v1::WatchResponse>& messages, int detectors) {
  std::vector<NaiveBucket> buckets;
  for (const v1::WatchResponse& m : messages) {
    if (!m.has_outputs()) continue;
    const v1::DecimatedOutputs& o = m.outputs();
    int64_t sequence = o.first_sequence();
    for (int k = 0; k < o.samples_size(); ++k) {
      NaiveBucket b;
      b.first_sequence = sequence;
      sequence += o.samples(k);
      b.t_start = o.t_start_ns(k);
      b.t_end = o.t_end_ns(k);
      b.samples = o.samples(k);
      for (int d = 0; d < detectors; ++d) {
        const v1::DecimatedDetector& dd = o.detectors(d);
        for (const v1::Envelope* e : {&dd.residual(), &dd.delta(), &dd.s1(), &dd.s2()}) {
          b.min.push_back(e->min(k));
          b.max.push_back(e->max(k));
        }
        b.flags.push_back(dd.flags(k));
        DetectorState state = DetectorState::kMonitoring;
        EXPECT_TRUE(formats::DetectorStateFromProto(dd.state(k), &state));
        b.worst.push_back(Rank(state));
      }
      for (int c = 0; c < o.inputs_size(); ++c) {
        b.input_min.push_back(o.inputs(c).min(k));
        b.input_max.push_back(o.inputs(c).max(k));
      }
      buckets.push_back(b);
    }
  }
  return buckets;
}

void ExpectBucketsEqual(const std::vector<NaiveBucket>& expected, const std::vector<NaiveBucket>& actual,
                        bool inputs) {
  ASSERT_EQ(expected.size(), actual.size());
  for (size_t k = 0; k < expected.size(); ++k) {
    const NaiveBucket& e = expected[k];
    const NaiveBucket& a = actual[k];
    ASSERT_EQ(e.samples, a.samples) << "bucket " << k;
    ASSERT_EQ(e.t_start, a.t_start) << "bucket " << k;
    ASSERT_EQ(e.t_end, a.t_end) << "bucket " << k;
    ASSERT_EQ(e.flags, a.flags) << "bucket " << k;
    ASSERT_EQ(e.worst, a.worst) << "bucket " << k;
    ASSERT_EQ(e.min.size(), a.min.size());
    for (size_t s = 0; s < e.min.size(); ++s) {
      ASSERT_TRUE(SameBits(e.min[s], a.min[s])) << "bucket " << k << " series " << s;
      ASSERT_TRUE(SameBits(e.max[s], a.max[s])) << "bucket " << k << " series " << s;
    }
    if (inputs) {
      ASSERT_EQ(e.input_min, a.input_min) << "bucket " << k;
      ASSERT_EQ(e.input_max, a.input_max) << "bucket " << k;
    }
  }
}

class WatchRateTest : public ::testing::TestWithParam<double> {};

TEST_P(WatchRateTest, EnvelopesEqualANaiveMinMaxOverAlignedBuckets) {
  const Recording recording = Slice(Ref().recording, 0, 20000);
  const Offline offline = RunOffline(Ref().config, recording);
  const double rate = GetParam();
  const int64_t length = rate == 0 ? 1 : static_cast<int64_t>(std::ceil(1000.0 / rate));
  SessionLimits limits;
  limits.max_samples_per_output_message = 500;
  std::unique_ptr<Session> session = NewSession(limits);
  FakeStream stream;
  const uint64_t attachment = MustAttach(*session, AttachFresh(), &stream);
  v1::WatchRequest request;
  request.set_max_points_per_second(rate);
  request.set_include_inputs(true);
  FakeWatch early;
  ASSERT_TRUE(session->AddWatcher(request, &early, kNow).ok());
  std::mt19937 rng(5);
  int64_t done = 0;
  FakeWatch late;
  const int64_t late_from = 7777;  // joins mid-bucket: its first bucket is partial
  while (done < recording.size()) {
    int64_t n = std::min<int64_t>(recording.size() - done, std::uniform_int_distribution<int64_t>(1, 1500)(rng));
    if (done < late_from && done + n > late_from) n = late_from - done;
    ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(recording, done, n), kNow).ok());
    done += n;
    if (done == late_from) {
      ASSERT_TRUE(session->AddWatcher(request, &late, kNow).ok());
    }
  }
  ASSERT_TRUE(early.messages.front().has_session());
  // Complete buckets only: the samples after the last full bucket are still open.
  const int64_t complete = recording.size() / length * length;
  ExpectBucketsEqual(NaiveBuckets(offline, recording, 0, complete, length),
                     ReceivedBuckets(early.messages, offline.detectors), true);
  ExpectBucketsEqual(NaiveBuckets(offline, recording, late_from, complete, length),
                     ReceivedBuckets(late.messages, offline.detectors), true);
  for (const v1::WatchResponse& m : early.messages) {
    if (m.has_outputs()) {
      ASSERT_LE(m.outputs().samples_size(), 500);
    }
  }
  // Every change exact.
  std::vector<v1::DetectorChange> changes;
  for (const v1::WatchResponse& m : early.messages) {
    if (m.has_changes()) changes.insert(changes.end(), m.changes().changes().begin(), m.changes().changes().end());
  }
  ExpectChangesEqual(NaiveChanges(offline.rows, offline.detectors, recording.time_ns), changes);
  // Close sends the open partial bucket.
  session->Close(v1::SESSION_STATE_CLOSED, "", kNow);
  ExpectBucketsEqual(NaiveBuckets(offline, recording, 0, recording.size(), length),
                     ReceivedBuckets(early.messages, offline.detectors), true);
}

INSTANTIATE_TEST_SUITE_P(Rates, WatchRateTest, ::testing::Values(0.0, 50.0, 30.0, 1.0),
                         [](const auto& info) { return absl::StrCat(static_cast<int>(info.param), "PerSecond"); });

TEST(SessionWatchTest, SlowWatcherIsDecimatedThenDroppedWhileTheBenchStreamIsUnaffected) {
  const Recording& recording = Ref().recording;
  const Offline& offline = ReferenceOffline();
  SessionLimits limits;
  limits.watch_queue_decimate = 10;
  limits.watch_queue_drop = 40;
  std::unique_ptr<Session> session = NewSession(limits);
  FakeStream stream;
  const uint64_t attachment = MustAttach(*session, AttachFresh(), &stream);
  FakeWatch stuck(/*drains=*/false);
  FakeWatch fine;
  v1::WatchRequest request;
  request.set_max_points_per_second(100);
  ASSERT_TRUE(session->AddWatcher(request, &stuck, kNow).ok());
  ASSERT_TRUE(session->AddWatcher(request, &fine, kNow).ok());
  for (int64_t done = 0; done < recording.size(); done += 100) {
    ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(recording, done, 100), kNow).ok());
  }
  std::vector<double> rates;
  bool dropped = false;
  for (const v1::WatchResponse& m : stuck.messages) {
    if (m.has_notice() && m.notice().kind() == v1::WatchNotice::KIND_DECIMATED) rates.push_back(m.notice().rate());
    if (m.has_notice() && m.notice().kind() == v1::WatchNotice::KIND_DROPPED) dropped = true;
  }
  ASSERT_GE(rates.size(), 2u);
  EXPECT_EQ(rates[0], 50.0);  // 100 points/s at 1 kHz is 10 samples a point; then 20
  EXPECT_EQ(rates[1], 25.0);
  EXPECT_TRUE(dropped);
  ASSERT_TRUE(stuck.ended.has_value());
  EXPECT_EQ(stuck.ended->code(), absl::StatusCode::kResourceExhausted);
  EXPECT_THAT(stuck.ended->message(), HasSubstr("watcher fell behind: 41 messages queued"));
  EXPECT_FALSE(fine.ended.has_value());
  EXPECT_EQ(session->Snapshot().watchers(), 1);
  ExpectRowsEqual(offline.rows, CollectOutputs(stream.messages, offline.detectors).rows);
}

TEST(SessionWatchTest, WatcherLimitAndBadRequestsGetSpecificCodes) {
  SessionLimits limits;
  limits.max_watchers_per_session = 2;
  std::unique_ptr<Session> session = NewSession(limits);
  FakeWatch a, b, c;
  ASSERT_TRUE(session->AddWatcher(v1::WatchRequest(), &a, kNow).ok());
  absl::StatusOr<uint64_t> second = session->AddWatcher(v1::WatchRequest(), &b, kNow);
  ASSERT_TRUE(second.ok());
  absl::StatusOr<uint64_t> third = session->AddWatcher(v1::WatchRequest(), &c, kNow);
  EXPECT_EQ(third.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_THAT(third.status().message(), HasSubstr("max_watchers_per_session"));
  session->RemoveWatcher(*second);
  EXPECT_TRUE(session->AddWatcher(v1::WatchRequest(), &c, kNow).ok());
  session->RemoveWatcher(*second);  // already gone: nothing happens
  EXPECT_EQ(session->Snapshot().watchers(), 2);

  std::unique_ptr<Session> other = NewSession();
  v1::WatchRequest request;
  for (double rate : {-1.0, 1000.5, static_cast<double>(NAN), static_cast<double>(INFINITY)}) {
    request.set_max_points_per_second(rate);
    EXPECT_EQ(other->AddWatcher(request, &a, kNow).status().code(), absl::StatusCode::kInvalidArgument) << rate;
  }
  request.set_max_points_per_second(10);
  for (double history : {-1.0, static_cast<double>(INFINITY)}) {
    request.set_history_s(history);
    EXPECT_EQ(other->AddWatcher(request, &a, kNow).status().code(), absl::StatusCode::kInvalidArgument) << history;
  }
}

TEST(SessionWatchTest, HistoryComesFromTheRingAndSaysWhenItIsTruncated) {
  const Recording recording = Slice(Ref().recording, 0, 6000);
  const Offline offline = RunOffline(Ref().config, recording);
  SessionLimits limits;
  limits.replay_buffer_samples = 4000;
  std::unique_ptr<Session> session = NewSession(limits);
  FakeStream stream;
  const uint64_t attachment = MustAttach(*session, AttachFresh(), &stream);
  for (int64_t done = 0; done < recording.size(); done += 1000) {
    ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(recording, done, 1000), kNow).ok());
  }
  v1::WatchRequest request;
  request.set_max_points_per_second(100);  // 10 samples a bucket
  request.set_history_s(2.0);              // 2 s before the last sample (5.999 s): from 3.999 s
  FakeWatch watch;
  ASSERT_TRUE(session->AddWatcher(request, &watch, kNow).ok());
  for (const v1::WatchResponse& m : watch.messages) EXPECT_FALSE(m.has_notice());
  ExpectBucketsEqual(NaiveBuckets(offline, recording, 3999, 6000, 10), ReceivedBuckets(watch.messages, 4), false);

  request.set_history_s(5.0);  // from 0.999 s, but the ring holds 2000..5999
  FakeWatch truncated;
  ASSERT_TRUE(session->AddWatcher(request, &truncated, kNow).ok());
  ASSERT_GE(truncated.messages.size(), 2u);
  EXPECT_EQ(truncated.messages[1].notice().kind(), v1::WatchNotice::KIND_HISTORY_TRUNCATED);
  EXPECT_THAT(truncated.messages[1].notice().message(), HasSubstr("sequences 2000..5999"));
  ExpectBucketsEqual(NaiveBuckets(offline, recording, 2000, 6000, 10), ReceivedBuckets(truncated.messages, 4), false);
}

// ---------------------------------------------------------------------------------------------
// Create

using hotfire::testing::DeterministicBytes;

std::string Sha256OfDeterministicBytes(const google::protobuf::MessageLite& message) {
  const std::string bytes = DeterministicBytes(message);
  unsigned char digest[32];
  unsigned int length = 0;
  EVP_Digest(bytes.data(), bytes.size(), digest, &length, EVP_sha256(), nullptr);
  std::string hex;
  for (unsigned int i = 0; i < length; ++i) absl::StrAppendFormat(&hex, "%02x", digest[i]);
  return hex;
}

TEST(SessionCreateTest, DetectorInfoSaysWhatAFlagIsEvidenceOfAndTheLambdaDecidedWith) {
  v1::CreateSessionRequest request = ReferenceRequest();
  v1::Detector* rls = request.mutable_config()->mutable_detectors(0);
  rls->mutable_hold()->set_enabled(true);
  rls->mutable_cusum()->set_target_false_alarms_per_hour(2.0);
  rls->set_s2_meaning("leak or blockage");
  v1::Detector* group = request.mutable_config()->add_detectors();
  group->set_name("alarm");
  group->mutable_group()->add_members("rls_c");
  group->mutable_group()->add_members("p_out_redline");
  std::unique_ptr<Session> session = NewSession({}, request);
  ASSERT_NE(session, nullptr);
  const v1::Session s = session->Snapshot();
  ASSERT_EQ(s.detectors_size(), 5);
  EXPECT_EQ(s.detectors(0).evidence(), "fault_state");  // held
  EXPECT_EQ(s.detectors(0).s2_meaning(), "leak or blockage");
  const double t_det = rls->delta().t_det();
  EXPECT_EQ(s.detectors(0).threshold_factor(), *LambdaForFalseAlarmRate(2.0, 1000.0, t_det));  // from the target
  EXPECT_EQ(s.detectors(1).evidence(), "change");       // the paper's EKF learns what it flags
  EXPECT_EQ(s.detectors(2).evidence(), "fault_state");  // a redline
  EXPECT_FALSE(s.detectors(2).has_threshold_factor());
  EXPECT_EQ(s.detectors(4).kind(), "group");
  EXPECT_EQ(s.detectors(4).evidence(), "fault_state");  // both members hold a fault as a state
  EXPECT_EQ(s.detectors(4).residual_unit(), "1");
}

TEST(SessionCreateTest, SnapshotDescribesTheRunAndItsDetectors) {
  std::unique_ptr<Session> session = NewSession();
  const v1::Session s = session->Snapshot();
  EXPECT_EQ(s.session_id(), "s-1");
  EXPECT_EQ(s.run_id(), "reference_run");
  EXPECT_EQ(s.tenant(), "tenant");
  EXPECT_EQ(s.state(), v1::SESSION_STATE_OPEN);
  EXPECT_EQ(s.config_sha256(), Sha256OfDeterministicBytes(Ref().config));
  EXPECT_EQ(s.create_time().seconds(), absl::ToUnixSeconds(kNow));
  EXPECT_FALSE(s.has_close_time());
  EXPECT_EQ(s.next_sequence(), 0);
  ASSERT_EQ(s.detectors_size(), 4);
  EXPECT_EQ(s.detectors(0).kind(), "rls");
  EXPECT_EQ(s.detectors(0).residual_unit(), "kg/(s Pa^0.5 (kg/s)^0.125)");
  EXPECT_EQ(s.detectors(1).kind(), "ekf");
  EXPECT_EQ(s.detectors(1).residual_unit(), "Pa");
  EXPECT_EQ(s.detectors(1).s1_flag(), "p_out_below_model");
  EXPECT_EQ(s.detectors(2).kind(), "redline");
  EXPECT_EQ(s.detectors(2).residual_unit(), "Pa");
  EXPECT_EQ(s.detectors(3).kind(), "signal");
  EXPECT_EQ(session->detector_count(), 4);
  EXPECT_EQ(session->run_id(), "reference_run");
}

TEST(SessionCreateTest, SameRequestComparesRunIdRecordAndConfiguration) {
  std::unique_ptr<Session> session = NewSession();
  EXPECT_TRUE(session->SameRequest(ReferenceRequest()));
  v1::CreateSessionRequest other = ReferenceRequest();
  other.mutable_record()->set_description("changed");
  EXPECT_FALSE(session->SameRequest(other));
  other = ReferenceRequest();
  other.mutable_config()->mutable_detectors(3)->mutable_cusum()->set_threshold_factor(3);
  EXPECT_FALSE(session->SameRequest(other));
  EXPECT_FALSE(session->SameRequest(ReferenceRequest("another_run")));
}

struct CreateCase {
  std::string name;
  absl::StatusCode code;
  std::string message;
  void (*mutate)(v1::CreateSessionRequest*, SessionLimits*);
};

class CreateValidationTest : public ::testing::TestWithParam<CreateCase> {};

TEST_P(CreateValidationTest, RefusesWithTheFieldNamed) {
  v1::CreateSessionRequest request = ReferenceRequest();
  SessionLimits limits;
  GetParam().mutate(&request, &limits);
  absl::StatusOr<std::unique_ptr<Session>> session = Session::Create("s-1", "t", request, limits, kNow);
  EXPECT_EQ(session.status().code(), GetParam().code) << session.status();
  EXPECT_THAT(std::string(session.status().message()), HasSubstr(GetParam().message));
}

INSTANTIATE_TEST_SUITE_P(
    Cases, CreateValidationTest,
    ::testing::Values(
        CreateCase{"NoRunId", absl::StatusCode::kInvalidArgument, "run_id: is required",
                   [](v1::CreateSessionRequest* r, SessionLimits*) { r->set_run_id(""); }},
        CreateCase{"RunIdCharset", absl::StatusCode::kInvalidArgument, "run_id: character 3 (0x20) is not allowed",
                   [](v1::CreateSessionRequest* r, SessionLimits*) { r->set_run_id("run 1"); }},
        CreateCase{"RunIdLength", absl::StatusCode::kInvalidArgument,
                   "run_id: 129 characters exceeds the limit of 128 (max_run_id_length)",
                   [](v1::CreateSessionRequest* r, SessionLimits*) { r->set_run_id(std::string(129, 'r')); }},
        CreateCase{"ConfigRunIdDiffers", absl::StatusCode::kInvalidArgument,
                   "config.run_id: 'reference_run' differs from run_id 'other'",
                   [](v1::CreateSessionRequest* r, SessionLimits*) { r->set_run_id("other"); }},
        CreateCase{"BenchTooLong", absl::StatusCode::kInvalidArgument, "record.bench: 300 characters",
                   [](v1::CreateSessionRequest* r, SessionLimits*) {
                     r->mutable_record()->set_bench(std::string(300, 'b'));
                   }},
        CreateCase{"DescriptionTooLong", absl::StatusCode::kInvalidArgument, "record.description",
                   [](v1::CreateSessionRequest* r, SessionLimits*) {
                     r->mutable_record()->set_description(std::string(5000, 'd'));
                   }},
        CreateCase{"TooManyDetectors", absl::StatusCode::kResourceExhausted,
                   "detectors: 4 exceeds the limit of 3 (max_detectors)",
                   [](v1::CreateSessionRequest*, SessionLimits* l) { l->max_detectors = 3; }},
        CreateCase{"TooManyChannels", absl::StatusCode::kResourceExhausted, "channels: 5 exceeds the limit of 4",
                   [](v1::CreateSessionRequest*, SessionLimits* l) { l->max_channels = 4; }},
        CreateCase{"TooManyArmingCommands", absl::StatusCode::kResourceExhausted, "arming: 3 exceeds the limit of 2",
                   [](v1::CreateSessionRequest*, SessionLimits* l) { l->max_arming_commands = 2; }},
        CreateCase{"ThetaInSecondsTooLong", absl::StatusCode::kResourceExhausted,
                   "detectors[0].delta.theta: 300000 samples exceeds the limit of 200000 (max_theta_samples)",
                   [](v1::CreateSessionRequest* r, SessionLimits*) {
                     r->mutable_config()->mutable_detectors(0)->mutable_delta()->mutable_theta()->set_seconds(300);
                   }},
        CreateCase{"ReferenceWindowTooLong", absl::StatusCode::kResourceExhausted,
                   "detectors[3].signal.reference.window: 2000 samples exceeds the limit of 1000",
                   [](v1::CreateSessionRequest* r, SessionLimits* l) {
                     l->max_theta_samples = 1000;
                     r->mutable_config()->mutable_detectors(3)->mutable_signal()->mutable_reference()->mutable_window()
                         ->set_seconds(2.0);
                   }},
        CreateCase{"ConfigErrorPassedThrough", absl::StatusCode::kInvalidArgument, "detectors[0].delta.theta",
                   [](v1::CreateSessionRequest* r, SessionLimits*) {
                     r->mutable_config()->mutable_detectors(0)->mutable_delta()->mutable_theta()->set_samples(1);
                   }},
        CreateCase{"UnknownArmingDetector", absl::StatusCode::kInvalidArgument, "arming[0].detector",
                   [](v1::CreateSessionRequest* r, SessionLimits*) {
                     r->mutable_config()->mutable_arming(0)->set_detector("nope");
                   }}),
    [](const auto& info) { return info.param.name; });

// ---------------------------------------------------------------------------------------------
// Durability: the journal gets every input before it takes effect, and Recover rebuilds the
// session from it.

// Keeps records in memory; fails with `failure` while it is set.
class MemoryJournal : public SessionJournal {
 public:
  explicit MemoryJournal(std::vector<v1::SessionLogRecord>* records) : records_(records) {}
  absl::Status Append(const v1::SessionLogRecord& record) override {
    if (!failure.ok()) return failure;
    records_->push_back(record);
    return absl::OkStatus();
  }
  absl::Status failure;

 private:
  std::vector<v1::SessionLogRecord>* records_;
};

v1::SessionLogRecord CreateRecord(const v1::CreateSessionRequest& request) {
  v1::SessionLogRecord record;
  *record.mutable_time() = TimestampFromTime(kNow);
  record.mutable_create()->set_session_id("s-1");
  record.mutable_create()->set_tenant("tenant");
  *record.mutable_create()->mutable_request() = request;
  return record;
}

// What belongs to one life of the server, not to the run (docs/durability.md): the stream
// attached now, the watchers, and the counts of stream activity that changed nothing.
void ClearThisLife(v1::Session* session) {
  session->clear_attached();
  session->clear_watchers();
  session->mutable_counts()->clear_attaches();
  session->mutable_counts()->clear_takeovers();
  session->mutable_counts()->clear_batches_rejected();
  session->mutable_counts()->clear_duplicate_samples();
}

// Everything a resuming client and a reviewer see of the run.
std::string RecordBytes(const Session& session) {
  v1::RunSummary summary = session.Summary();
  ClearThisLife(summary.mutable_session());
  v1::RunExport bundle = session.Export("v");
  ClearThisLife(bundle.mutable_summary()->mutable_session());
  // Text, so that a difference reads as one (doubles are printed to round-trip exactly).
  return summary.DebugString() + bundle.DebugString();
}

TEST(SessionRecoveryTest, RecoveredSessionEqualsTheLiveOneAndGoesOnBitForBit) {
  const Recording& recording = Ref().recording;
  const int64_t total = recording.size();
  const int64_t crash = total * 2 / 3;  // after the leak's first alarms
  std::vector<v1::SessionLogRecord> records{CreateRecord(ReferenceRequest())};
  std::unique_ptr<Session> live = NewSession();
  live->SetJournal(std::make_unique<MemoryJournal>(&records));
  FakeStream stream;
  const uint64_t attachment = MustAttach(*live, AttachFresh(), &stream);
  absl::Time now = kNow;
  int64_t done = 0;
  int batches = 0;
  for (int64_t size : BatchSizes(crash, 700, 7)) {
    now += absl::Milliseconds(100);
    ASSERT_TRUE(live->ProcessBatch(attachment, MakeBatch(recording, done, size), now).ok());
    if (++batches == 3) {  // a resend overlapping what was processed: logged, not stepped twice
      ASSERT_TRUE(live->ProcessBatch(attachment, MakeBatch(recording, done - 50, size + 50), now).ok());
    }
    if (batches == 5) {  // a disarm and a re-arm from the stream
      v1::Arm arm;
      arm.set_detector(Ref().config.detectors(0).name());
      arm.set_armed(false);
      ASSERT_TRUE(live->ApplyArm(attachment, arm, Caller{}, now).ok());
      arm.set_armed(true);
      ASSERT_TRUE(live->ApplyArm(attachment, arm, Caller{}, now + absl::Milliseconds(1)).ok());
    }
    done += size;
  }
  // A batch missing a channel: its sequence numbers are consumed, and must stay so.
  v1::SampleBatch ragged = MakeBatch(recording, done, 200);
  ragged.mutable_columns()->RemoveLast();
  ASSERT_TRUE(live->ProcessBatch(attachment, ragged, now).ok());
  ASSERT_NE(LastRejection(stream.messages), nullptr);
  done += 200;
  const std::vector<v1::AlarmEvent> events = CollectEvents(stream.messages);
  ASSERT_FALSE(events.empty());
  ASSERT_EQ(events[0].kind(), v1::AlarmEvent::KIND_RAISED);
  v1::Acknowledge ack;
  ack.set_event_id(events[0].id());
  ack.set_by("operator-1");
  ack.set_note("leak? checking");
  ASSERT_TRUE(live->Acknowledge(ack, Caller{}, now).ok());

  const absl::Time restart = now + absl::Minutes(2);
  absl::StatusOr<std::unique_ptr<Session>> recovered = Session::Recover(records, SessionLimits{}, restart);
  ASSERT_TRUE(recovered.ok()) << recovered.status();
  Session& back = **recovered;
  EXPECT_EQ(RecordBytes(back), RecordBytes(*live));
  EXPECT_EQ(back.last_activity(), restart);

  // A client resuming from an earlier point gets the same outputs and events from both.
  v1::Attach resume = AttachFresh();
  resume.set_received_outputs_through(done - 1500);
  resume.set_received_event_id(0);
  FakeStream live_resumed, back_resumed;
  const uint64_t live_id = MustAttach(*live, resume, &live_resumed);
  const uint64_t back_id = MustAttach(back, resume, &back_resumed);
  ASSERT_EQ(live_resumed.messages.size(), back_resumed.messages.size());
  ASSERT_TRUE(live_resumed.messages[0].has_attached());
  for (FakeStream* stream : {&live_resumed, &back_resumed}) {
    EXPECT_TRUE(stream->messages[0].attached().resumed());
    ClearThisLife(stream->messages[0].mutable_attached()->mutable_session());
    stream->messages[0].mutable_attached()->clear_took_over();  // the live one still had its stream
  }
  for (size_t i = 0; i < live_resumed.messages.size(); ++i) {
    EXPECT_EQ(DeterministicBytes(live_resumed.messages[i]), DeterministicBytes(back_resumed.messages[i]))
        << "message " << i;
  }
  // And the run goes on identically in both.
  live_resumed.messages.clear();
  back_resumed.messages.clear();
  while (done < total) {
    const int64_t size = std::min<int64_t>(900, total - done);
    now += absl::Milliseconds(100);
    ASSERT_TRUE(live->ProcessBatch(live_id, MakeBatch(recording, done, size), now).ok());
    ASSERT_TRUE(back.ProcessBatch(back_id, MakeBatch(recording, done, size), now).ok());
    done += size;
  }
  live->Close(v1::SESSION_STATE_CLOSED, "done", now);
  back.Close(v1::SESSION_STATE_CLOSED, "done", now);
  ASSERT_EQ(live_resumed.messages.size(), back_resumed.messages.size());
  for (size_t i = 0; i < live_resumed.messages.size(); ++i) {
    ASSERT_EQ(DeterministicBytes(live_resumed.messages[i]), DeterministicBytes(back_resumed.messages[i]))
        << "message " << i;
  }
  EXPECT_EQ(RecordBytes(back), RecordBytes(*live));
  // The live session's journal ends with the close: recovering it gives the closed run.
  ASSERT_TRUE(records.back().has_close());
  absl::StatusOr<std::unique_ptr<Session>> closed = Session::Recover(records, SessionLimits{}, restart);
  ASSERT_TRUE(closed.ok()) << closed.status();
  EXPECT_FALSE((*closed)->open());
  EXPECT_EQ(RecordBytes(**closed), RecordBytes(*live));
}

TEST(SessionRecoveryTest, AnInputTheJournalCannotStoreIsRefusedAndHasNoEffect) {
  std::vector<v1::SessionLogRecord> records{CreateRecord(ReferenceRequest())};
  std::unique_ptr<Session> session = NewSession();
  auto journal = std::make_unique<MemoryJournal>(&records);
  MemoryJournal* disk = journal.get();
  session->SetJournal(std::move(journal));
  FakeStream stream;
  const uint64_t attachment = MustAttach(*session, AttachFresh(), &stream);
  ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(Ref().recording, 0, 4000), kNow).ok());
  std::vector<v1::AlarmEvent> events;
  for (int64_t done = 4000; events.empty() && done < Ref().recording.size(); done += 2000) {
    ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(Ref().recording, done, 2000), kNow).ok());
    events = CollectEvents(stream.messages);
  }
  ASSERT_FALSE(events.empty());
  const int64_t next = session->Snapshot().next_sequence();
  const size_t stored = records.size();

  disk->failure = absl::ResourceExhaustedError("/data/sessions/s-1.log: No space left on device");
  stream.messages.clear();
  ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(Ref().recording, next, 500), kNow).ok());
  const v1::BatchRejected* rejected = LastRejection(stream.messages);
  ASSERT_NE(rejected, nullptr);
  EXPECT_EQ(rejected->reason(), v1::BatchRejected::REASON_NOT_DURABLE);
  EXPECT_FALSE(rejected->consumed());
  EXPECT_EQ(rejected->next_sequence(), next);
  EXPECT_THAT(rejected->message(), HasSubstr("No space left on device"));
  EXPECT_EQ(AckedThrough(stream.messages), -2);  // nothing acknowledged
  EXPECT_TRUE(CollectOutputs(stream.messages, 1).t_ns.empty());
  v1::Arm arm;
  arm.set_armed(false);
  ASSERT_TRUE(session->ApplyArm(attachment, arm, Caller{}, kNow).ok());
  ASSERT_NE(LastControl(stream.messages), nullptr);
  EXPECT_FALSE(LastControl(stream.messages)->ok());
  v1::Acknowledge ack;
  ack.set_event_id(events[0].id());
  ack.set_by("operator-1");
  absl::StatusOr<v1::AlarmEvent> refused = session->Acknowledge(ack, Caller{}, kNow);
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_EQ(records.size(), stored);
  EXPECT_EQ(session->Snapshot().next_sequence(), next);
  EXPECT_EQ(session->Snapshot().counts().alarms_acknowledged(), 0);

  // Space is back: the same batch is processed, the acknowledgement kept.
  disk->failure = absl::OkStatus();
  ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(Ref().recording, next, 500), kNow).ok());
  EXPECT_EQ(AckedThrough(stream.messages), next + 499);
  ASSERT_TRUE(session->Acknowledge(ack, Caller{}, kNow).ok());
  EXPECT_EQ(records.size(), stored + 2);
  absl::StatusOr<std::unique_ptr<Session>> back = Session::Recover(records, SessionLimits{}, kNow);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(RecordBytes(**back), RecordBytes(*session));
}

// A group-commit journal (--fsync batch) whose disk the test drives: appends are "written" at
// once, and become durable only when the test reports a sync, as the store's syncer does. What
// it records lives in a Disk the test owns (the session destroys the journal at close).
struct Disk {
  std::vector<v1::SessionLogRecord> records;
  SessionJournal::SyncedCallback synced;
  int sync_requests = 0;
  int syncs_now = 0;
  absl::Status sync_failure;
};
class GroupCommitJournal : public SessionJournal {
 public:
  explicit GroupCommitJournal(Disk* disk) : disk_(disk) {}
  absl::Status Append(const v1::SessionLogRecord& record) override {
    disk_->records.push_back(record);
    return absl::OkStatus();
  }
  bool group_commit() const override { return true; }
  uint64_t appended() const override { return disk_->records.size(); }
  void SetSyncedCallback(SyncedCallback callback) override { disk_->synced = std::move(callback); }
  void RequestSync() override { ++disk_->sync_requests; }
  absl::StatusOr<uint64_t> SyncNow() override {
    ++disk_->syncs_now;
    if (!disk_->sync_failure.ok()) return disk_->sync_failure;
    return appended();
  }

 private:
  Disk* const disk_;
};

// A session over a GroupCommitJournal on `disk`, its create record on disk.
std::unique_ptr<Session> GroupCommitSession(Disk* disk) {
  std::unique_ptr<Session> session = NewSession();
  disk->records.push_back(CreateRecord(ReferenceRequest()));
  session->SetJournal(std::make_unique<GroupCommitJournal>(disk));
  return session;
}

// The promise of session_journal.h under group commit: nothing the stream is told about a batch
// (its outputs, its acknowledgement) goes out before the batch's record is on disk, and then
// everything goes, in order.
TEST(SessionGroupCommitTest, NothingAboutABatchReachesTheStreamBeforeItsRecordIsOnDisk) {
  Disk disk;
  Disk* journal = &disk;
  std::unique_ptr<Session> session = GroupCommitSession(&disk);
  ASSERT_TRUE(journal->synced != nullptr);
  FakeStream stream;
  const uint64_t attachment = MustAttach(*session, AttachFresh(), &stream);
  EXPECT_EQ(journal->syncs_now, 0) << "nothing was waiting for the disk at the attach";
  const size_t after_attach = stream.messages.size();
  ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(Ref().recording, 0, 100), kNow).ok());
  ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(Ref().recording, 100, 100), kNow).ok());
  EXPECT_EQ(journal->records.size(), 3u);
  EXPECT_EQ(journal->sync_requests, 2);
  EXPECT_EQ(stream.messages.size(), after_attach) << "told about batches that are not on disk";
  // The processing itself went on: the session is at 200, the stream does not know yet.
  EXPECT_EQ(session->Snapshot().next_sequence(), 200);

  journal->synced(2, absl::OkStatus());  // the create and the first batch
  EXPECT_EQ(AckedThrough(stream.messages), 99);
  EXPECT_EQ(CollectOutputs(stream.messages, ReferenceOffline().detectors).t_ns.size(), 100u);
  journal->synced(3, absl::OkStatus());
  EXPECT_EQ(AckedThrough(stream.messages), 199);
  EXPECT_EQ(CollectOutputs(stream.messages, ReferenceOffline().detectors).t_ns.size(), 200u);
  journal->synced(3, absl::OkStatus());  // a late report changes nothing
  EXPECT_EQ(CollectOutputs(stream.messages, ReferenceOffline().detectors).t_ns.size(), 200u);
}

TEST(SessionGroupCommitTest, AnAttachAnAcknowledgementAndACloseWaitForTheDiskThemselves) {
  Disk disk;
  Disk* journal = &disk;
  std::unique_ptr<Session> session = GroupCommitSession(&disk);
  FakeStream first;
  const uint64_t attachment = MustAttach(*session, AttachFresh(), &first);
  std::vector<v1::AlarmEvent> events;
  for (int64_t done = 0; events.empty() && done < 50'000; done += 5'000) {
    ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(Ref().recording, done, 5'000), kNow).ok());
    journal->synced(journal->records.size(), absl::OkStatus());
    events = CollectEvents(first.messages);
  }
  ASSERT_FALSE(events.empty());
  const int64_t next = session->Snapshot().next_sequence();
  // Unsynced, then a resume from another stream: the attach syncs before it replays.
  ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(Ref().recording, next, 100), kNow).ok());
  FakeStream second;
  v1::Attach resume = AttachFresh();
  resume.set_received_outputs_through(next - 1);
  resume.set_received_event_id(events.back().id());
  MustAttach(*session, resume, &second);
  EXPECT_EQ(journal->syncs_now, 1);
  EXPECT_EQ(CollectOutputs(second.messages, ReferenceOffline().detectors).t_ns.size(), 100u) << "the resume replays the synced batch";
  // An out-of-band acknowledgement is on disk before it is answered.
  v1::Acknowledge ack;
  ack.set_event_id(events[0].id());
  ack.set_by("operator-1");
  ASSERT_TRUE(session->Acknowledge(ack, Caller{}, kNow).ok());
  EXPECT_EQ(journal->syncs_now, 2);
  // So is the close.
  session->Close(v1::SESSION_STATE_CLOSED, "done", kNow);
  EXPECT_EQ(journal->syncs_now, 3);
  EXPECT_TRUE(journal->records.back().has_close());
}

TEST(SessionGroupCommitTest, AFailedSyncEndsTheStreamTellsNothingItHeldAndRefusesWhatFollows) {
  Disk disk;
  Disk* journal = &disk;
  std::unique_ptr<Session> session = GroupCommitSession(&disk);
  FakeStream stream;
  const uint64_t attachment = MustAttach(*session, AttachFresh(), &stream);
  ASSERT_TRUE(session->ProcessBatch(attachment, MakeBatch(Ref().recording, 0, 100), kNow).ok());
  journal->synced(1, absl::DataLossError("/data/sessions/s-1.log: fdatasync: Input/output error"));
  ASSERT_TRUE(stream.ended.has_value());
  EXPECT_EQ(stream.ended->code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(stream.ended->message(), HasSubstr("Input/output error"));
  EXPECT_LT(AckedThrough(stream.messages), 0) << "acknowledged what may not be on disk";
  EXPECT_TRUE(CollectOutputs(stream.messages, ReferenceOffline().detectors).t_ns.empty());
  // Nothing more is accepted in this life: a new attach is refused, naming the log.
  FakeStream again;
  absl::StatusOr<uint64_t> refused = session->Attach(AttachFresh(), &again, Caller{}, kNow);
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(refused.status().message(), HasSubstr("could not be synced"));
  v1::Acknowledge ack;
  ack.set_event_id(1);
  ack.set_by("operator-1");
  EXPECT_FALSE(session->Acknowledge(ack, Caller{}, kNow).ok());
}

TEST(SessionRecoveryTest, RecordsThatDoNotMakeASessionAreDataLoss) {
  EXPECT_EQ(Session::Recover({}, SessionLimits{}, kNow).status().code(), absl::StatusCode::kDataLoss);
  std::vector<v1::SessionLogRecord> records{CreateRecord(ReferenceRequest()), v1::SessionLogRecord()};
  absl::StatusOr<std::unique_ptr<Session>> empty_input = Session::Recover(records, SessionLimits{}, kNow);
  EXPECT_EQ(empty_input.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_THAT(empty_input.status().message(), HasSubstr("record 1"));
  records[1].mutable_close()->set_state(v1::SESSION_STATE_CLOSED);
  records.push_back(records[1]);
  absl::StatusOr<std::unique_ptr<Session>> after_close = Session::Recover(records, SessionLimits{}, kNow);
  EXPECT_EQ(after_close.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_THAT(after_close.status().message(), HasSubstr("follows the close"));
  // A create that today's limits refuse is reported with the limit named.
  SessionLimits tight;
  tight.max_detectors = 1;
  absl::StatusOr<std::unique_ptr<Session>> refused =
      Session::Recover(std::span(records).first(1), tight, kNow);
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_THAT(refused.status().message(), HasSubstr("no longer passes"));
}


// ---------------------------------------------------------------------------------------------
// Slices: StartBatch / ContinueBatch step a large batch a bounded number of samples at a time
// (what the stream reactor does), with the outputs, events and acknowledgements of ProcessBatch.

// 300 samples per slice with the reference run's detectors.
SessionLimits SlicedLimits() {
  SessionLimits limits;
  limits.slice_detector_steps = 300 * ReferenceOffline().detectors;
  return limits;
}

int CountOutputs(const std::vector<v1::StreamResponse>& messages) {
  return static_cast<int>(std::count_if(messages.begin(), messages.end(), [](const auto& m) { return m.has_outputs(); }));
}

int CountAcks(const std::vector<v1::StreamResponse>& messages) {
  return static_cast<int>(std::count_if(messages.begin(), messages.end(), [](const auto& m) { return m.has_ack(); }));
}

TEST(SessionSliceTest, ALargeBatchIsSteppedInSeveralSlicesWithTheOfflineOutputsAndOneAcknowledgement) {
  const Recording& recording = Ref().recording;
  const Offline& offline = ReferenceOffline();
  std::vector<v1::SessionLogRecord> records = {CreateRecord(ReferenceRequest())};
  std::unique_ptr<Session> session = NewSession(SlicedLimits());
  session->SetJournal(std::make_unique<MemoryJournal>(&records));
  FakeStream stream;
  const uint64_t attachment = MustAttach(*session, AttachFresh(), &stream);
  constexpr int64_t kBatch = 2'500;  // 9 slices: 8 of 300 and one of 100
  int64_t done = 0;
  while (done < recording.size()) {
    const int64_t n = std::min(kBatch, recording.size() - done);
    const size_t before = stream.messages.size();
    absl::StatusOr<bool> more = session->StartBatch(attachment, MakeBatch(recording, done, n), kNow);
    ASSERT_TRUE(more.ok()) << more.status();
    ASSERT_EQ(*more, n > 300);
    const std::vector<v1::StreamResponse> first(stream.messages.begin() + before, stream.messages.end());
    EXPECT_EQ(CountOutputs(first), 1) << "the first slice's outputs go out at once";
    EXPECT_EQ(CountAcks(first), 0) << "no acknowledgement before the last slice";
    int continues = 0;  // ContinueBatch calls, the last (which returns false) included
    for (bool left = *more; left;) {
      ASSERT_EQ(AckedThrough(stream.messages), done - 1) << "acknowledged while slices were left";
      left = session->ContinueBatch();
      ++continues;
      ASSERT_EQ(session->batch_pending(), left);
    }
    EXPECT_FALSE(session->ContinueBatch()) << "nothing is left to continue";
    const int64_t slices = (n + 299) / 300;
    EXPECT_EQ(continues + 1, slices) << "batch at " << done;
    const std::vector<v1::StreamResponse> all(stream.messages.begin() + before, stream.messages.end());
    EXPECT_EQ(CountOutputs(all), slices);
    EXPECT_EQ(CountAcks(all), 1);
    done += n;
    ASSERT_EQ(AckedThrough(stream.messages), done - 1);
  }
  const Received received = CollectOutputs(stream.messages, offline.detectors);
  for (size_t i = 0; i < received.sequences.size(); ++i) ASSERT_EQ(received.sequences[i], static_cast<int64_t>(i));
  ExpectRowsEqual(offline.rows, received.rows);
  ExpectEngineEventsEqual(offline.events, CollectEvents(stream.messages), 1);
  // One journal record per batch, not per slice, and one batch counted per batch.
  const int64_t batches = (recording.size() + kBatch - 1) / kBatch;
  EXPECT_EQ(static_cast<int64_t>(records.size()), 1 + batches);
  EXPECT_EQ(session->Snapshot().counts().batches_processed(), batches);
  EXPECT_EQ(session->Snapshot().counts().samples_processed(), recording.size());
}

TEST(SessionSliceTest, AnInputFromElsewhereStepsThePendingBatchFirstSoTheJournalOrderHolds) {
  const Recording& recording = Ref().recording;
  std::vector<v1::SessionLogRecord> records = {CreateRecord(ReferenceRequest())};
  std::unique_ptr<Session> session = NewSession(SlicedLimits());
  session->SetJournal(std::make_unique<MemoryJournal>(&records));
  FakeStream stream;
  const uint64_t attachment = MustAttach(*session, AttachFresh(), &stream);
  // Up to the first alarm, in slices, then a batch left half done.
  int64_t done = 0;
  while (CollectEvents(stream.messages).empty()) {
    ASSERT_LT(done, recording.size()) << "the reference run raises an alarm";
    ASSERT_TRUE(session->StartBatch(attachment, MakeBatch(recording, done, 1'000), kNow).ok());
    while (session->ContinueBatch()) {
    }
    done += 1'000;
  }
  const v1::AlarmEvent raised = CollectEvents(stream.messages).front();
  ASSERT_TRUE(*session->StartBatch(attachment, MakeBatch(recording, done, 1'000), kNow));
  ASSERT_TRUE(session->ContinueBatch());
  EXPECT_EQ(session->Snapshot().next_sequence(), done + 600) << "two slices of 300 stepped";
  // An acknowledgement out of band (AcknowledgeAlarm) applies after the whole batch, as the
  // journal has it (the batch's record came first).
  v1::Acknowledge ack;
  ack.set_event_id(raised.id());
  ack.set_by("operator");
  absl::StatusOr<v1::AlarmEvent> acknowledged = session->Acknowledge(ack, Caller{"tenant", "op", "r2"}, kNow);
  ASSERT_TRUE(acknowledged.ok()) << acknowledged.status();
  EXPECT_FALSE(session->batch_pending());
  EXPECT_EQ(acknowledged->decided_sequence(), done + 999);
  EXPECT_EQ(AckedThrough(stream.messages), done + 999);
  EXPECT_FALSE(session->ContinueBatch()) << "the stream's late continuation finds nothing left";
  // Recovery replays the journal (the batch whole, then the acknowledgement): the same run.
  absl::StatusOr<std::unique_ptr<Session>> recovered = Session::Recover(records, SlicedLimits(), kNow);
  ASSERT_TRUE(recovered.ok()) << recovered.status();
  EXPECT_EQ(RecordBytes(**recovered), RecordBytes(*session));
  // Close, too, steps what is left before it finishes the detectors.
  done += 1'000;
  ASSERT_TRUE(*session->StartBatch(attachment, MakeBatch(recording, done, 1'000), kNow));
  const v1::RunSummary summary = session->Close(v1::SESSION_STATE_CLOSED, "done", kNow);
  EXPECT_EQ(summary.session().counts().samples_processed(), done + 1'000);
  EXPECT_EQ(summary.last_t_ns(), recording.time_ns[done + 999]);
}

}  // namespace
}  // namespace hotfire::server
