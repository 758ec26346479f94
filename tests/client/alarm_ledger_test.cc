// AlarmLedger: a moved run's alarm events delivered once, in the run's ids, and its
// acknowledgements made again in the new session. Sequences written by hand as two sessions of
// one run would produce them.
#include "hotfire/client/alarm_ledger.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace hotfire::client {
namespace {

using Kind = v1::AlarmEvent::Kind;

v1::AlarmEvent Event(uint64_t id, Kind kind, int32_t detector, int64_t start_ns, uint64_t episode_event_id = 0,
                     std::string by = "", std::string note = "") {
  v1::AlarmEvent e;
  e.set_id(id);
  e.set_kind(kind);
  e.set_detector(detector);
  e.set_direction(v1::AlarmEvent::DIRECTION_S2);
  e.set_start_ns(start_ns);
  e.set_episode_event_id(episode_event_id);
  e.set_acknowledged_by(std::move(by));
  e.set_note(std::move(note));
  return e;
}

constexpr Kind kRaised = v1::AlarmEvent::KIND_RAISED;
constexpr Kind kCleared = v1::AlarmEvent::KIND_CLEARED;
constexpr Kind kAcked = v1::AlarmEvent::KIND_ACKNOWLEDGED;

TEST(AlarmLedgerTest, TheFirstSessionsEventsPassAsTheyAre) {
  AlarmLedger ledger;
  for (const v1::AlarmEvent& e : {Event(1, kRaised, 0, 100), Event(2, kAcked, 0, 100, 1, "ann"),
                                  Event(3, kCleared, 0, 100, 1)}) {
    const std::optional<v1::AlarmEvent> out = ledger.Admit(e);
    ASSERT_TRUE(out.has_value());
    EXPECT_EQ(out->id(), e.id());
    EXPECT_EQ(out->episode_event_id(), e.episode_event_id());
  }
  EXPECT_EQ(ledger.suppressed(), 0);
}

// Session 1: raised A (1), acknowledged by ann (2), raised B (3); lost. Session 2, fed the same
// samples and more: raised A (1), ann's acknowledgement made again (2), raised B (3), cleared A
// (4), and raised C (5). Only the clear of A and C are new: run ids 4 and 5.
TEST(AlarmLedgerTest, AMovedRunsRepeatedEventsAreSuppressedAndNewOnesGetTheRunsNextIds) {
  AlarmLedger ledger;
  ASSERT_TRUE(ledger.Admit(Event(1, kRaised, 0, 100)));
  ASSERT_TRUE(ledger.Admit(Event(2, kAcked, 0, 100, 1, "ann", "seen")));
  ASSERT_TRUE(ledger.Admit(Event(3, kRaised, 1, 150)));

  ledger.BeginSession();
  const v1::AlarmEvent raised_again = Event(1, kRaised, 0, 100);
  EXPECT_FALSE(ledger.Admit(raised_again));
  const std::vector<v1::Acknowledge> due = ledger.TakeAcksFor(raised_again);
  ASSERT_EQ(due.size(), 1u);
  EXPECT_EQ(due[0].event_id(), 1u);
  EXPECT_EQ(due[0].by(), "ann");
  EXPECT_EQ(due[0].note(), "seen");
  EXPECT_TRUE(ledger.TakeAcksFor(raised_again).empty()) << "made once per session";
  EXPECT_FALSE(ledger.Admit(Event(2, kAcked, 0, 100, 1, "ann", "seen")));
  EXPECT_FALSE(ledger.Admit(Event(3, kRaised, 1, 150)));
  const std::optional<v1::AlarmEvent> cleared = ledger.Admit(Event(4, kCleared, 0, 100, 1));
  ASSERT_TRUE(cleared.has_value());
  EXPECT_EQ(cleared->id(), 4u);
  EXPECT_EQ(cleared->episode_event_id(), 1u);  // the run's id of A's RAISED
  const std::optional<v1::AlarmEvent> c = ledger.Admit(Event(5, kRaised, 0, 300));
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(c->id(), 5u);
  EXPECT_EQ(ledger.suppressed(), 3);
}

// The ids shift when a session's acknowledgements fall elsewhere: session 2 has no
// acknowledgement before B, so B is its id 2, while the run knows B as 3.
TEST(AlarmLedgerTest, ARunIdMapsToTheCurrentSessionsIdOfTheSameEpisode) {
  AlarmLedger ledger;
  ASSERT_TRUE(ledger.Admit(Event(1, kRaised, 0, 100)));
  ASSERT_TRUE(ledger.Admit(Event(2, kAcked, 0, 100, 1, "ann")));
  ASSERT_TRUE(ledger.Admit(Event(3, kRaised, 1, 150)));
  EXPECT_EQ(*ledger.SessionEventId(3), 3u);

  ledger.BeginSession();
  EXPECT_EQ(ledger.SessionEventId(3).status().code(), absl::StatusCode::kFailedPrecondition);
  ASSERT_FALSE(ledger.Admit(Event(1, kRaised, 0, 100)));
  ASSERT_FALSE(ledger.Admit(Event(2, kRaised, 1, 150)));
  EXPECT_EQ(*ledger.SessionEventId(3), 2u);
  EXPECT_EQ(ledger.SessionEventId(2).status().code(), absl::StatusCode::kNotFound) << "2 is an acknowledgement";
  EXPECT_EQ(ledger.SessionEventId(9).status().code(), absl::StatusCode::kNotFound);
}

TEST(AlarmLedgerTest, AnAcknowledgementAskedForBeforeAMoveIsMadeWhenTheNewSessionRaisesItsEpisode) {
  AlarmLedger ledger;
  ASSERT_TRUE(ledger.Admit(Event(1, kRaised, 0, 100)));
  // Asked for and sent, but its ACKNOWLEDGED event never came back: the session was lost.
  absl::StatusOr<std::optional<v1::Acknowledge>> now = ledger.Want(1, "bob", "");
  ASSERT_TRUE(now.ok());
  ASSERT_TRUE(now->has_value());
  EXPECT_EQ((*now)->event_id(), 1u);

  ledger.BeginSession();
  // Asked for again after the move, before the new session reached the episode: it waits.
  absl::StatusOr<std::optional<v1::Acknowledge>> waiting = ledger.Want(1, "carol", "");
  ASSERT_TRUE(waiting.ok());
  EXPECT_FALSE(waiting->has_value());
  const v1::AlarmEvent raised = Event(1, kRaised, 0, 100);
  ASSERT_FALSE(ledger.Admit(raised));
  const std::vector<v1::Acknowledge> due = ledger.TakeAcksFor(raised);
  ASSERT_EQ(due.size(), 2u);
  EXPECT_EQ(due[0].by(), "bob");
  EXPECT_EQ(due[1].by(), "carol");
  // Their events are new to the handler: run ids after the highest delivered.
  const std::optional<v1::AlarmEvent> bob = ledger.Admit(Event(2, kAcked, 0, 100, 1, "bob"));
  ASSERT_TRUE(bob.has_value());
  EXPECT_EQ(bob->id(), 2u);
  EXPECT_EQ(bob->episode_event_id(), 1u);
  EXPECT_EQ(ledger.Want(7, "x", "").status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace hotfire::client
