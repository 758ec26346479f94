#include "hotfire/client/delivery_cursor.h"

#include <cstdint>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace hotfire::client {
namespace {

// Outputs of samples [first, first + n) for two detectors; every field of sample s carries s so
// that trimming can be checked field by field.
v1::Outputs MakeOutputs(int64_t first, int64_t n) {
  v1::Outputs out;
  out.set_first_sequence(first);
  for (int d = 0; d < 2; ++d) out.add_detectors();
  for (int64_t s = first; s < first + n; ++s) {
    out.add_t_ns(s * 1000);
    for (int d = 0; d < 2; ++d) {
      v1::DetectorSeries* series = out.mutable_detectors(d);
      const double v = static_cast<double>(s) + 0.5 * d;
      series->add_residual(v);
      series->add_delta(v + 1);
      series->add_s1(v + 2);
      series->add_s2(v + 3);
      series->add_flags(static_cast<uint32_t>(s % 8));
      series->add_state(v1::DETECTOR_STATE_MONITORING);
      series->add_input_fault(v1::INPUT_FAULT_UNSPECIFIED);
      series->add_estimate(v + 4);
      series->add_nis(v + 5);
      series->add_covariance(v + 6);
    }
  }
  return out;
}

void ExpectSamples(const v1::Outputs& out, int64_t first, int64_t n) {
  ASSERT_EQ(out.first_sequence(), first);
  ASSERT_EQ(out.t_ns_size(), n);
  for (int64_t i = 0; i < n; ++i) {
    const int64_t s = first + i;
    EXPECT_EQ(out.t_ns(i), s * 1000);
    for (int d = 0; d < 2; ++d) {
      const v1::DetectorSeries& series = out.detectors(d);
      const double v = static_cast<double>(s) + 0.5 * d;
      EXPECT_EQ(series.residual(i), v);
      EXPECT_EQ(series.delta(i), v + 1);
      EXPECT_EQ(series.s1(i), v + 2);
      EXPECT_EQ(series.s2(i), v + 3);
      EXPECT_EQ(series.flags(i), static_cast<uint32_t>(s % 8));
      EXPECT_EQ(series.state_size(), n);
      EXPECT_EQ(series.input_fault_size(), n);
      EXPECT_EQ(series.estimate(i), v + 4);
      EXPECT_EQ(series.nis(i), v + 5);
      EXPECT_EQ(series.covariance(i), v + 6);
    }
  }
}

TEST(DeliveryCursorTest, StartsWithNothingDelivered) {
  const DeliveryCursor cursor;
  EXPECT_FALSE(cursor.has_outputs());
  EXPECT_EQ(cursor.outputs_through(), -1);
  EXPECT_EQ(cursor.event_id(), 0u);
}

TEST(DeliveryCursorTest, AdmitsNewOutputsAndAdvancesToTheirLastSample) {
  DeliveryCursor cursor;
  v1::Outputs out = MakeOutputs(0, 10);
  ASSERT_TRUE(cursor.Admit(&out));
  ExpectSamples(out, 0, 10);
  EXPECT_EQ(cursor.outputs_through(), 9);
  EXPECT_TRUE(cursor.has_outputs());
}

TEST(DeliveryCursorTest, TrimsAReplayThatStartsBeforeTheCursorInEverySeries) {
  DeliveryCursor cursor(6, 0);
  v1::Outputs out = MakeOutputs(4, 6);  // 4..9; 4..6 already delivered
  ASSERT_TRUE(cursor.Admit(&out));
  ExpectSamples(out, 7, 3);
  EXPECT_EQ(cursor.outputs_through(), 9);
  EXPECT_EQ(cursor.duplicate_samples(), 3);
}

TEST(DeliveryCursorTest, RefusesOutputsEntirelyDeliveredBefore) {
  DeliveryCursor cursor(9, 0);
  v1::Outputs out = MakeOutputs(5, 5);
  EXPECT_FALSE(cursor.Admit(&out));
  EXPECT_EQ(cursor.outputs_through(), 9);
  EXPECT_EQ(cursor.duplicate_samples(), 5);
}

TEST(DeliveryCursorTest, AJumpForwardPastRejectedSamplesMovesTheCursor) {
  DeliveryCursor cursor(9, 0);
  v1::Outputs out = MakeOutputs(20, 5);  // 10..19 were rejected and consumed
  ASSERT_TRUE(cursor.Admit(&out));
  ExpectSamples(out, 20, 5);
  EXPECT_EQ(cursor.outputs_through(), 24);
}

TEST(DeliveryCursorTest, ChangesBeforeTheCursorAreDroppedButTheRangeStillCounts) {
  DeliveryCursor cursor(10, 0);
  v1::DetectorChanges changes;
  changes.set_first_sequence(5);
  changes.set_last_sequence(20);
  for (int64_t s : {6, 10, 11, 19}) changes.add_changes()->set_sequence(s);
  ASSERT_TRUE(cursor.Admit(&changes));
  ASSERT_EQ(changes.changes_size(), 2);
  EXPECT_EQ(changes.changes(0).sequence(), 11);
  EXPECT_EQ(changes.changes(1).sequence(), 19);
  EXPECT_EQ(changes.first_sequence(), 11);
  EXPECT_EQ(cursor.outputs_through(), 20);

  v1::DetectorChanges empty;  // no change in 21..30: still delivered, the samples were seen
  empty.set_first_sequence(21);
  empty.set_last_sequence(30);
  EXPECT_TRUE(cursor.Admit(&empty));
  EXPECT_EQ(cursor.outputs_through(), 30);

  v1::DetectorChanges old;
  old.set_first_sequence(25);
  old.set_last_sequence(30);
  EXPECT_FALSE(cursor.Admit(&old));
}

TEST(DeliveryCursorTest, EventsAreAdmittedOnceInIdOrder) {
  DeliveryCursor cursor(-1, 3);
  v1::AlarmEvent e;
  e.set_id(3);
  EXPECT_FALSE(cursor.Admit(e));
  e.set_id(4);
  EXPECT_TRUE(cursor.Admit(e));
  EXPECT_FALSE(cursor.Admit(e));
  EXPECT_EQ(cursor.event_id(), 4u);
  EXPECT_EQ(cursor.duplicate_events(), 2);
}

// A stream of outputs cut into messages at random and re-sent from random earlier points (as a
// server replaying more than asked would): what the cursor admits is every sample exactly once.
class DeliveryCursorRandomTest : public ::testing::TestWithParam<uint32_t> {};

TEST_P(DeliveryCursorRandomTest, AdmitsEverySampleExactlyOnceWhateverTheOverlaps) {
  std::mt19937 rng(GetParam());
  constexpr int64_t kSamples = 3000;
  DeliveryCursor cursor;
  std::vector<int64_t> delivered;
  int64_t sent = 0;  // the server's position
  while (sent < kSamples) {
    if (std::uniform_int_distribution<int>(0, 9)(rng) == 0) {  // replay from a bit earlier
      sent = std::max<int64_t>(0, sent - std::uniform_int_distribution<int64_t>(1, 100)(rng));
    }
    const int64_t n = std::min<int64_t>(kSamples - sent, std::uniform_int_distribution<int64_t>(1, 60)(rng));
    v1::Outputs out = MakeOutputs(sent, n);
    if (cursor.Admit(&out)) {
      ExpectSamples(out, out.first_sequence(), out.t_ns_size());
      for (int i = 0; i < out.t_ns_size(); ++i) delivered.push_back(out.t_ns(i) / 1000);
    }
    sent += n;
  }
  ASSERT_EQ(delivered.size(), static_cast<size_t>(kSamples));
  for (int64_t i = 0; i < kSamples; ++i) ASSERT_EQ(delivered[i], i);
}

INSTANTIATE_TEST_SUITE_P(Seeds, DeliveryCursorRandomTest, ::testing::Values(1u, 5u, 99u, 4242u));

}  // namespace
}  // namespace hotfire::client
