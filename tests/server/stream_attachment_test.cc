#include "hotfire/server/stream_attachment.h"

#include <optional>
#include <vector>

#include "absl/status/status.h"
#include "absl/time/time.h"
#include "gtest/gtest.h"
#include "hotfire/server/session.h"

namespace hotfire::server {
namespace {

class FakeStreamSink : public StreamSink {
 public:
  void Send(v1::StreamResponse response) override { sent.push_back(std::move(response)); }
  void End(absl::Status status) override { ended = std::move(status); }
  std::vector<v1::StreamResponse> sent;
  std::optional<absl::Status> ended;
};

// A session at sequence 100 whose replay buffer (40 samples) holds 60..99.
HeldOutputs Held6099() {
  HeldOutputs held;
  held.first = 60;
  held.last = 99;
  held.dropped_any = true;
  held.last_dropped_sequence = 59;
  held.capacity = 40;
  return held;
}

v1::Attach Received(int64_t outputs_through) {
  v1::Attach attach;
  attach.set_has_received_outputs(true);
  attach.set_received_outputs_through(outputs_through);
  return attach;
}

EventLog NoEvents() { return EventLog({}, 10); }

TEST(StreamAttachmentTest, ReplaysOutputsAfterTheReceivedSequence) {
  const StreamAttachment stream("s-1");
  const EventLog events = NoEvents();
  absl::StatusOr<ResumePlan> plan = stream.Plan(Received(70), 100, Held6099(), events);
  ASSERT_TRUE(plan.ok()) << plan.status();
  EXPECT_EQ(plan->replay_outputs_from, 71);
  EXPECT_EQ(plan->mode, v1::OUTPUT_MODE_EVERY_SAMPLE);
  EXPECT_EQ(stream.Plan(Received(59), 100, Held6099(), events)->replay_outputs_from, 60);  // the oldest held
  EXPECT_EQ(stream.Plan(Received(99), 100, Held6099(), events)->replay_outputs_from, 100);  // nothing to replay
  EXPECT_EQ(stream.Plan(Received(-1), 0, HeldOutputs{}, events)->replay_outputs_from, 0);  // a fresh session
}

TEST(StreamAttachmentTest, RefusesWhatWasNeverProducedOrIsNoLongerHeld) {
  const StreamAttachment stream("s-1");
  const EventLog events = NoEvents();
  EXPECT_EQ(stream.Plan(Received(58), 100, Held6099(), events).status(),
            absl::OutOfRangeError("outputs from sequence 59 are no longer held; the replay buffer holds 60..99 "
                                  "(limit replay_buffer_samples=40)"));
  EXPECT_EQ(stream.Plan(v1::Attach(), 100, Held6099(), events).status().code(),  // from 0
            absl::StatusCode::kOutOfRange);
  EXPECT_EQ(stream.Plan(Received(100), 100, Held6099(), events).status(),
            absl::InvalidArgumentError("client claims outputs through 100 but the session has processed through 99"));
  EXPECT_EQ(stream.Plan(Received(-2), 100, Held6099(), events).status(),
            absl::InvalidArgumentError("attach.received_outputs_through: must be >= -1, got -2"));
  v1::Attach other = Received(99);
  other.set_session_id("s-2");
  EXPECT_EQ(stream.Plan(other, 100, Held6099(), events).status(),
            absl::InvalidArgumentError("attach.session_id: 's-2' is not session s-1"));
  v1::Attach mode = Received(99);
  mode.set_mode(static_cast<v1::OutputMode>(99));
  EXPECT_EQ(stream.Plan(mode, 100, Held6099(), events).status(),
            absl::InvalidArgumentError("attach.mode: unknown value 99"));
  v1::Attach event = Received(99);
  event.set_received_event_id(1);
  EXPECT_EQ(stream.Plan(event, 100, Held6099(), events).status(),
            absl::InvalidArgumentError("client claims events through id 1 but the session's last event is 0"));
}

TEST(StreamAttachmentTest, ReplaysEventsAfterTheReceivedId) {
  EventLog events({v1::DetectorInfo()}, 10);
  AlarmEvent raised;
  events.AddFromEngine(raised, 0, absl::UnixEpoch());  // 1
  events.AddFromEngine(raised, 0, absl::UnixEpoch());  // 2
  const StreamAttachment stream("s-1");
  v1::Attach attach = Received(99);
  attach.set_received_event_id(1);
  attach.set_mode(v1::OUTPUT_MODE_CHANGES);
  absl::StatusOr<ResumePlan> plan = stream.Plan(attach, 100, Held6099(), events);
  ASSERT_TRUE(plan.ok()) << plan.status();
  EXPECT_EQ(plan->replay_events_after, 1u);
  EXPECT_EQ(plan->mode, v1::OUTPUT_MODE_CHANGES);
}

TEST(StreamAttachmentTest, ANewAttachTakesOverAndOnlyTheCurrentOneCounts) {
  StreamAttachment stream("s-1");
  FakeStreamSink first;
  FakeStreamSink second;
  const StreamAttachment::Attached a = stream.Attach(&first, v1::OUTPUT_MODE_EVERY_SAMPLE, "bench-1");
  EXPECT_EQ(a.id, 1u);
  EXPECT_FALSE(a.took_over);
  EXPECT_FALSE(a.resumed);
  const StreamAttachment::Attached b = stream.Attach(&second, v1::OUTPUT_MODE_CHANGES, "bench-2");
  EXPECT_EQ(b.id, 2u);
  EXPECT_TRUE(b.took_over);
  EXPECT_TRUE(b.resumed);
  ASSERT_TRUE(first.ended.has_value());
  EXPECT_EQ(*first.ended, absl::AbortedError("taken over by a new attach from bench-2"));
  EXPECT_EQ(stream.sink(), &second);
  EXPECT_EQ(stream.mode(), v1::OUTPUT_MODE_CHANGES);
  EXPECT_EQ(stream.Check(1),
            absl::AbortedError("attachment 1 is no longer attached to session s-1 (taken over or detached)"));
  EXPECT_TRUE(stream.Check(2).ok());
  EXPECT_FALSE(stream.Detach(1));  // the old stream's end does not detach the new one
  EXPECT_EQ(stream.sink(), &second);
  EXPECT_TRUE(stream.Detach(2));
  EXPECT_EQ(stream.sink(), nullptr);
  EXPECT_EQ(stream.Check(2).code(), absl::StatusCode::kAborted);
  const StreamAttachment::Attached c = stream.Attach(&first, v1::OUTPUT_MODE_EVERY_SAMPLE, "bench-1");
  EXPECT_EQ(c.id, 3u);
  EXPECT_FALSE(c.took_over);
  EXPECT_TRUE(c.resumed);
  stream.End(absl::OkStatus());
  EXPECT_TRUE(first.ended->ok());
  EXPECT_EQ(stream.sink(), nullptr);
}

TEST(StreamAttachmentTest, ARecoveredRunsFirstAttachIsAResume) {
  StreamAttachment stream("s-1");
  stream.MarkHadStream();
  FakeStreamSink sink;
  EXPECT_TRUE(stream.Attach(&sink, v1::OUTPUT_MODE_EVERY_SAMPLE, "bench").resumed);
}

}  // namespace
}  // namespace hotfire::server
