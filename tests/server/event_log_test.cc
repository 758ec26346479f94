#include "hotfire/server/event_log.h"

#include <vector>

#include "absl/status/status.h"
#include "absl/time/time.h"
#include "gtest/gtest.h"

namespace hotfire::server {
namespace {

const absl::Time kNow = absl::FromUnixSeconds(1'700'000'000);

std::vector<v1::DetectorInfo> TwoDetectors() {
  std::vector<v1::DetectorInfo> infos(2);
  infos[0].set_name("valve");
  infos[0].set_s1_flag("VALVE_HIGH");
  infos[0].set_s2_flag("VALVE_LOW");
  infos[1].set_name("line");
  infos[1].set_s1_flag("LINE_LEAK");
  infos[1].set_s2_flag("LINE_BLOCK");
  return infos;
}

AlarmEvent Engine(AlarmEvent::Kind kind, int detector, FlagDirection direction, int64_t start_ns, int64_t end_ns,
                  int64_t decided_ns) {
  AlarmEvent e;
  e.kind = kind;
  e.detector = detector;
  e.direction = direction;
  e.start_ns = start_ns;
  e.end_ns = end_ns;
  e.decided_ns = decided_ns;
  return e;
}

v1::Acknowledge Ack(uint64_t id, const char* by, const char* note) {
  v1::Acknowledge ack;
  ack.set_event_id(id);
  ack.set_by(by);
  ack.set_note(note);
  return ack;
}

TEST(EventLogTest, NumbersEventsInOrderAndLinksEpisodesPerDetectorAndDirection) {
  EventLog log(TwoDetectors(), 100);
  const v1::AlarmEvent a =
      log.AddFromEngine(Engine(AlarmEvent::Kind::kRaised, 0, FlagDirection::kS1, 100, 100, 110), 11, kNow);
  const v1::AlarmEvent b =
      log.AddFromEngine(Engine(AlarmEvent::Kind::kRaised, 1, FlagDirection::kS2, 120, 120, 130), 13, kNow);
  const v1::AlarmEvent c =
      log.AddFromEngine(Engine(AlarmEvent::Kind::kCleared, 0, FlagDirection::kS1, 100, 140, 150), 15, kNow);
  EXPECT_EQ(a.id(), 1u);
  EXPECT_EQ(a.kind(), v1::AlarmEvent::KIND_RAISED);
  EXPECT_EQ(a.flag(), "VALVE_HIGH");
  EXPECT_EQ(a.detector_name(), "valve");
  EXPECT_EQ(a.direction(), v1::AlarmEvent::DIRECTION_S1);
  EXPECT_EQ(a.episode_event_id(), 0u);
  EXPECT_EQ(a.decided_sequence(), 11);
  EXPECT_EQ(a.decided_ns(), 110);
  EXPECT_EQ(b.id(), 2u);
  EXPECT_EQ(b.flag(), "LINE_BLOCK");
  EXPECT_EQ(b.direction(), v1::AlarmEvent::DIRECTION_S2);
  EXPECT_EQ(c.id(), 3u);
  EXPECT_EQ(c.kind(), v1::AlarmEvent::KIND_CLEARED);
  EXPECT_EQ(c.episode_event_id(), 1u);  // the valve's S1 episode, not the line's
  EXPECT_EQ(c.start_ns(), 100);
  EXPECT_EQ(c.end_ns(), 140);
  EXPECT_EQ(log.last_id(), 3u);
  EXPECT_EQ(log.open_alarms(), 1);  // the line's episode
  ASSERT_EQ(log.held().size(), 3u);
  EXPECT_EQ(log.held()[2].id(), 3u);
}

TEST(EventLogTest, AcknowledgesOnlyHeldRaisedEventsAsEventsOfTheirOwn) {
  EventLog log(TwoDetectors(), 3);
  log.AddFromEngine(Engine(AlarmEvent::Kind::kRaised, 0, FlagDirection::kS1, 100, 100, 110), 11, kNow);  // 1
  log.AddFromEngine(Engine(AlarmEvent::Kind::kRaised, 1, FlagDirection::kS2, 120, 120, 130), 13, kNow);  // 2
  log.AddFromEngine(Engine(AlarmEvent::Kind::kCleared, 0, FlagDirection::kS1, 100, 140, 150), 15, kNow);  // 3

  absl::StatusOr<v1::AlarmEvent> cleared = log.RaisedForAcknowledge(3);
  EXPECT_EQ(cleared.status(), absl::InvalidArgumentError("event 3 is not a RAISED event (KIND_CLEARED); acknowledge "
                                                         "the episode's RAISED event"));
  EXPECT_EQ(log.RaisedForAcknowledge(0).status(), absl::NotFoundError("event 0 not found"));
  EXPECT_EQ(log.RaisedForAcknowledge(4).status(), absl::NotFoundError("event 4 not found"));

  absl::StatusOr<v1::AlarmEvent> raised = log.RaisedForAcknowledge(2);
  ASSERT_TRUE(raised.ok()) << raised.status();
  const v1::AlarmEvent ack = log.AddAcknowledged(*raised, Ack(2, "ops", "seen"), 990, 99, kNow);
  EXPECT_EQ(ack.id(), 4u);
  EXPECT_EQ(ack.kind(), v1::AlarmEvent::KIND_ACKNOWLEDGED);
  EXPECT_EQ(ack.episode_event_id(), 2u);
  EXPECT_EQ(ack.flag(), "LINE_BLOCK");
  EXPECT_EQ(ack.start_ns(), 120);
  EXPECT_EQ(ack.end_ns(), 120);
  EXPECT_EQ(ack.decided_ns(), 990);
  EXPECT_EQ(ack.decided_sequence(), 99);
  EXPECT_EQ(ack.acknowledged_by(), "ops");
  EXPECT_EQ(ack.note(), "seen");
  // Acknowledging does not close the episode.
  EXPECT_EQ(log.open_alarms(), 1);

  // Held: the newest 3 (ids 2, 3, 4); id 1 is gone but stays used.
  ASSERT_EQ(log.held().size(), 3u);
  EXPECT_EQ(log.held().front().id(), 2u);
  EXPECT_EQ(log.RaisedForAcknowledge(1).status(),
            absl::NotFoundError("event 1 is no longer held (limit max_events_per_session=3)"));
  // The same RAISED event may be acknowledged again.
  EXPECT_TRUE(log.RaisedForAcknowledge(2).ok());
}

TEST(EventLogTest, ResumeNeedsEveryEventAfterTheReceivedIdHeld) {
  EventLog log(TwoDetectors(), 2);
  for (int i = 0; i < 4; ++i) {  // ids 1..4; held 3, 4
    log.AddFromEngine(Engine(i % 2 == 0 ? AlarmEvent::Kind::kRaised : AlarmEvent::Kind::kCleared, 0,
                             FlagDirection::kS1, 100, 100, 110 + i),
                      11 + i, kNow);
  }
  EXPECT_EQ(log.CheckResume(5),
            absl::InvalidArgumentError("client claims events through id 5 but the session's last event is 4"));
  EXPECT_EQ(log.CheckResume(1), absl::OutOfRangeError("events after id 1 are no longer held; the session holds ids "
                                                      "3..4 (limit max_events_per_session=2)"));
  EXPECT_TRUE(log.CheckResume(2).ok());  // 3 and 4 are replayed
  EXPECT_TRUE(log.CheckResume(4).ok());  // nothing to replay
}

TEST(EventLogTest, HoldsNothingWithoutRoomButKeepsNumbering) {
  EventLog log(TwoDetectors(), 0);
  log.AddFromEngine(Engine(AlarmEvent::Kind::kRaised, 0, FlagDirection::kS1, 100, 100, 110), 11, kNow);
  log.AddFromEngine(Engine(AlarmEvent::Kind::kRaised, 1, FlagDirection::kS1, 100, 100, 110), 11, kNow);
  EXPECT_TRUE(log.held().empty());
  EXPECT_EQ(log.last_id(), 2u);
  EXPECT_TRUE(log.CheckResume(2).ok());
  EXPECT_EQ(log.CheckResume(1).code(), absl::StatusCode::kOutOfRange);
  EXPECT_EQ(log.RaisedForAcknowledge(1).status(),
            absl::NotFoundError("event 1 is no longer held (limit max_events_per_session=0)"));
}

}  // namespace
}  // namespace hotfire::server
