#include "hotfire/client/unacked_batches.h"

#include <cstdint>
#include <deque>
#include <random>
#include <set>
#include <vector>

#include <gtest/gtest.h>

namespace hotfire::client {
namespace {

// A batch of `n` samples whose sample k (counting from `first_id`) carries its id everywhere:
// t_ns = id * 1000, column "a" = id, column "b" = -id. The ids let the tests see which samples
// a batch holds after trimming.
v1::SampleBatch MakeBatch(int64_t first_id, int64_t n) {
  v1::SampleBatch batch;
  v1::Column* a = batch.add_columns();
  a->set_channel("a");
  v1::Column* b = batch.add_columns();
  b->set_channel("b");
  for (int64_t i = first_id; i < first_id + n; ++i) {
    batch.add_t_ns(i * 1000);
    a->add_values(static_cast<double>(i));
    b->add_values(-static_cast<double>(i));
  }
  return batch;
}

// Every held sample's id, checking on the way that its sequence number, time and both columns agree.
std::vector<int64_t> HeldIds(const UnackedBatches& held) {
  std::vector<int64_t> ids;
  for (const v1::SampleBatch& batch : held.held()) {
    EXPECT_EQ(batch.columns(0).values_size(), batch.t_ns_size());
    EXPECT_EQ(batch.columns(1).values_size(), batch.t_ns_size());
    for (int i = 0; i < batch.t_ns_size(); ++i) {
      const int64_t id = batch.t_ns(i) / 1000;
      EXPECT_EQ(batch.first_sequence() + i, id) << "sequence numbers follow the samples";
      EXPECT_EQ(batch.columns(0).values(i), static_cast<double>(id));
      EXPECT_EQ(batch.columns(1).values(i), -static_cast<double>(id));
      ids.push_back(id);
    }
  }
  return ids;
}

TEST(UnackedBatchesTest, PushNumbersBatchesConsecutivelyFromTheRebasedSequence) {
  UnackedBatches held;
  ASSERT_TRUE(held.Rebase(100).ok());
  EXPECT_EQ(held.Push(MakeBatch(100, 3)), 100);
  EXPECT_EQ(held.Push(MakeBatch(103, 1)), 103);
  EXPECT_EQ(held.Push(MakeBatch(104, 5)), 104);
  EXPECT_EQ(held.next_sequence(), 109);
  EXPECT_EQ(held.samples(), 9);
  EXPECT_EQ(held.batches(), 3u);
  EXPECT_EQ(held.first_sequence(), 100);
  ASSERT_NE(held.BatchStartingAt(103), nullptr);
  EXPECT_EQ(held.BatchStartingAt(103)->t_ns_size(), 1);
  EXPECT_EQ(held.BatchStartingAt(102), nullptr);
}

TEST(UnackedBatchesTest, RebaseWhileHoldingBatchesIsFailedPrecondition) {
  UnackedBatches held;
  held.Push(MakeBatch(0, 2));
  EXPECT_EQ(held.Rebase(10).code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(held.next_sequence(), 2);
}

TEST(UnackedBatchesTest, AcknowledgementInsideABatchTrimsItsFrontAndKeepsTheRest) {
  UnackedBatches held;
  held.Push(MakeBatch(0, 4));   // 0..3
  held.Push(MakeBatch(4, 4));   // 4..7
  EXPECT_EQ(held.Acknowledge(5), 6);  // 0..5 processed
  EXPECT_EQ(held.samples(), 2);
  EXPECT_EQ(held.first_sequence(), 6);
  EXPECT_EQ(HeldIds(held), (std::vector<int64_t>{6, 7}));
  ASSERT_NE(held.BatchStartingAt(6), nullptr);
  EXPECT_EQ(held.BatchStartingAt(6)->t_ns(0), 6000);
}

TEST(UnackedBatchesTest, AnOlderAcknowledgementDropsNothing) {
  UnackedBatches held;
  held.Push(MakeBatch(0, 4));
  EXPECT_EQ(held.Acknowledge(1), 2);
  EXPECT_EQ(held.Acknowledge(0), 0);
  EXPECT_EQ(held.Acknowledge(-1), 0);
  EXPECT_EQ(HeldIds(held), (std::vector<int64_t>{2, 3}));
}

TEST(UnackedBatchesTest, AcknowledgingEverythingEmptiesItAndKeepsTheNextSequence) {
  UnackedBatches held;
  held.Push(MakeBatch(0, 4));
  held.Push(MakeBatch(4, 1));
  EXPECT_EQ(held.Acknowledge(4), 5);
  EXPECT_TRUE(held.empty());
  EXPECT_EQ(held.samples(), 0);
  EXPECT_EQ(held.first_sequence(), 5);
  EXPECT_EQ(held.next_sequence(), 5);
}

TEST(UnackedBatchesTest, ResumeInsideABatchTrimsItSoTheResendStartsAtTheServersNextSequence) {
  UnackedBatches held;
  held.Push(MakeBatch(0, 10));
  held.Push(MakeBatch(10, 10));
  ASSERT_TRUE(held.Resume(13).ok());
  EXPECT_EQ(held.first_sequence(), 13);
  ASSERT_NE(held.BatchStartingAt(13), nullptr);
  EXPECT_EQ(held.BatchStartingAt(13)->t_ns_size(), 7);
  EXPECT_EQ(held.samples(), 7);
}

TEST(UnackedBatchesTest, ResumePastWhatWasAssignedIsFailedPreconditionAndDropsNothing) {
  UnackedBatches held;
  held.Push(MakeBatch(0, 5));
  const absl::Status s = held.Resume(6);
  EXPECT_EQ(s.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(s.message().find("another writer"), absl::string_view::npos) << s.message();
  EXPECT_EQ(held.samples(), 5);
  EXPECT_TRUE(held.Resume(5).ok());  // exactly everything processed
  EXPECT_TRUE(held.empty());
}

TEST(UnackedBatchesTest, DropConsumedRemovesThatBatchOnlyAndTheCursorMovesToTheNext) {
  UnackedBatches held;
  held.Push(MakeBatch(0, 3));
  held.Push(MakeBatch(3, 3));
  held.Push(MakeBatch(6, 3));
  EXPECT_EQ(held.DropConsumed(3, 3), 3);
  EXPECT_EQ(HeldIds(held), (std::vector<int64_t>{0, 1, 2, 6, 7, 8}));
  EXPECT_EQ(held.BatchStartingAt(3), nullptr);
  EXPECT_EQ(held.NextHeldFrom(3), 6);
  EXPECT_EQ(held.NextHeldFrom(7), 6);  // inside a batch: its start (the server skips duplicates)
  EXPECT_EQ(held.NextHeldFrom(9), 9);  // past everything: next_sequence
  EXPECT_EQ(held.next_sequence(), 9);  // consumed numbers are never reused
}

TEST(UnackedBatchesTest, DropConsumedOfARangeStraddlingBatchesKeepsBothOutsideParts) {
  UnackedBatches held;
  held.Push(MakeBatch(0, 4));
  held.Push(MakeBatch(4, 4));
  EXPECT_EQ(held.DropConsumed(2, 4), 4);  // 2..5
  EXPECT_EQ(HeldIds(held), (std::vector<int64_t>{0, 1, 6, 7}));
  EXPECT_NE(held.BatchStartingAt(0), nullptr);
  EXPECT_NE(held.BatchStartingAt(6), nullptr);
}

TEST(UnackedBatchesTest, TrimFrontRemovesTheSamplesFromTimesAndEveryColumn) {
  v1::SampleBatch batch = MakeBatch(20, 5);
  batch.set_first_sequence(20);
  UnackedBatches::TrimFront(&batch, 2);
  EXPECT_EQ(batch.first_sequence(), 22);
  ASSERT_EQ(batch.t_ns_size(), 3);
  EXPECT_EQ(batch.t_ns(0), 22000);
  EXPECT_EQ(batch.columns(0).values(0), 22.0);
  EXPECT_EQ(batch.columns(1).values(2), -24.0);
  UnackedBatches::TrimFront(&batch, 10);
  EXPECT_EQ(batch.t_ns_size(), 0);
  EXPECT_EQ(batch.columns(0).values_size(), 0);
}

// Random pushes, acknowledgements, resumes and consumed rejections against a naive model: the
// set of ids not yet processed nor consumed.
class UnackedBatchesRandomTest : public ::testing::TestWithParam<uint32_t> {};

TEST_P(UnackedBatchesRandomTest, HoldsExactlyTheSamplesNeitherProcessedNorConsumed) {
  std::mt19937 rng(GetParam());
  UnackedBatches held;
  std::set<int64_t> model;
  int64_t next = 0;
  std::uniform_int_distribution<int> op(0, 9);
  for (int step = 0; step < 2000; ++step) {
    const int o = op(rng);
    if (o < 5) {
      const int64_t n = std::uniform_int_distribution<int64_t>(1, 9)(rng);
      ASSERT_EQ(held.Push(MakeBatch(next, n)), next);
      for (int64_t i = next; i < next + n; ++i) model.insert(i);
      next += n;
    } else if (o < 7) {
      const int64_t p = std::uniform_int_distribution<int64_t>(held.first_sequence() - 3, next - 1)(rng);
      const size_t before = model.size();
      model.erase(model.begin(), model.upper_bound(p));
      EXPECT_EQ(held.Acknowledge(p), static_cast<int64_t>(before - model.size()));
    } else if (o < 9) {
      const int64_t s = std::uniform_int_distribution<int64_t>(held.first_sequence(), next)(rng);
      ASSERT_TRUE(held.Resume(s).ok());
      model.erase(model.begin(), model.lower_bound(s));
    } else if (!held.empty()) {
      const size_t k = std::uniform_int_distribution<size_t>(0, held.batches() - 1)(rng);
      const int64_t first = held.held()[k].first_sequence();
      const int64_t n = held.held()[k].t_ns_size();
      model.erase(model.lower_bound(first), model.lower_bound(first + n));
      EXPECT_EQ(held.DropConsumed(first, n), n);
    }
    ASSERT_EQ(HeldIds(held), std::vector<int64_t>(model.begin(), model.end())) << "step " << step;
    ASSERT_EQ(held.samples(), static_cast<int64_t>(model.size()));
    ASSERT_EQ(held.next_sequence(), next);
    ASSERT_EQ(held.first_sequence(), model.empty() ? next : *model.begin());
    for (const v1::SampleBatch& b : held.held()) ASSERT_EQ(held.BatchStartingAt(b.first_sequence()), &b);
  }
}

// A writer and a model server over a connection that breaks at random: the writer sends held
// batches from a cursor, the server processes in order and skips duplicates, acknowledgements
// arrive late or are lost with the connection, and each reconnect resumes from the server's next
// sequence. Every sample must be processed exactly once, in order.
TEST_P(UnackedBatchesRandomTest, ResumingFromTheServersNextSequenceProcessesEverySampleOnce) {
  std::mt19937 rng(GetParam());
  constexpr int64_t kSamples = 5000;
  UnackedBatches held;
  std::vector<int64_t> processed;   // by the model server, in order
  int64_t server_next = 0;
  std::deque<v1::SampleBatch> in_flight;  // written, not yet read by the server
  std::deque<int64_t> acks_in_flight;     // processed_through, not yet read by the client
  int64_t cursor = 0;
  int64_t pushed = 0;
  int breaks = 0;
  while (processed.size() < static_cast<size_t>(kSamples) || !held.empty()) {
    const int o = std::uniform_int_distribution<int>(0, 99)(rng);
    if (o < 30 && pushed < kSamples) {
      const int64_t n = std::min<int64_t>(kSamples - pushed, std::uniform_int_distribution<int64_t>(1, 50)(rng));
      held.Push(MakeBatch(pushed, n));
      pushed += n;
    } else if (o < 55) {  // the writer writes the batch at its cursor
      if (const v1::SampleBatch* b = held.BatchStartingAt(cursor)) {
        in_flight.push_back(*b);
        cursor += b->t_ns_size();
      }
    } else if (o < 80 && !in_flight.empty()) {  // the server reads one batch
      const v1::SampleBatch b = in_flight.front();
      in_flight.pop_front();
      ASSERT_LE(b.first_sequence(), server_next) << "a gap: the writer skipped samples";
      for (int i = 0; i < b.t_ns_size(); ++i) {
        if (b.first_sequence() + i < server_next) continue;  // duplicate, skipped
        processed.push_back(b.t_ns(i) / 1000);
        ++server_next;
      }
      acks_in_flight.push_back(server_next - 1);
    } else if (o < 95 && !acks_in_flight.empty()) {  // the client reads an acknowledgement
      held.Acknowledge(acks_in_flight.front());
      acks_in_flight.pop_front();
    } else if (o >= 98) {  // the connection breaks: what was in flight is lost both ways
      ++breaks;
      in_flight.clear();
      acks_in_flight.clear();
      ASSERT_TRUE(held.Resume(server_next).ok());
      cursor = server_next;
    }
  }
  ASSERT_EQ(processed.size(), static_cast<size_t>(kSamples));
  for (int64_t i = 0; i < kSamples; ++i) ASSERT_EQ(processed[i], i);
  EXPECT_GT(breaks, 0);
}

INSTANTIATE_TEST_SUITE_P(Seeds, UnackedBatchesRandomTest, ::testing::Values(1u, 2u, 3u, 17u, 2024u));

}  // namespace
}  // namespace hotfire::client
