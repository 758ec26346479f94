#include "hotfire/server/reply_gate.h"

#include <vector>

#include "gtest/gtest.h"

namespace hotfire::server {
namespace {

v1::StreamResponse Ack(int64_t through) {
  v1::StreamResponse response;
  response.mutable_ack()->set_processed_through(through);
  return response;
}

// What Release sent, as the acks' processed_through.
struct Sent {
  std::vector<int64_t> acks;
  std::function<void(v1::StreamResponse)> sink() {
    return [this](v1::StreamResponse r) { acks.push_back(r.ack().processed_through()); };
  }
};

TEST(ReplyGateTest, AnswersWaitForTheRecordsAppendedBeforeThemInOrder) {
  ReplyGate gate;
  gate.Start(2);  // the create and one batch, on disk
  EXPECT_FALSE(gate.MustHold());
  EXPECT_TRUE(gate.AllDurable());
  gate.RecordAppended();  // record 3
  EXPECT_TRUE(gate.MustHold());
  EXPECT_FALSE(gate.Hold(Ack(10)));  // waits for records [0, 3)
  gate.RecordAppended();  // record 4
  EXPECT_FALSE(gate.Hold(Ack(20)));  // waits for [0, 4)
  Sent sent;
  gate.Release(2, sent.sink());  // nothing new on disk
  EXPECT_TRUE(sent.acks.empty());
  gate.Release(3, sent.sink());
  EXPECT_EQ(sent.acks, (std::vector<int64_t>{10}));
  EXPECT_TRUE(gate.MustHold());
  gate.Release(4, sent.sink());
  EXPECT_EQ(sent.acks, (std::vector<int64_t>{10, 20}));
  EXPECT_FALSE(gate.MustHold());
  EXPECT_TRUE(gate.AllDurable());
}

TEST(ReplyGateTest, AnAnswerWaitsBehindAnEarlierOneEvenWhenItsRecordsAreOnDisk) {
  ReplyGate gate;
  gate.Start(0);
  gate.RecordAppended();
  gate.Hold(Ack(1));
  Sent sent;
  gate.Release(0, sent.sink());
  // Records [0, 1) are not on disk yet; an answer about nothing new still queues behind.
  EXPECT_TRUE(gate.MustHold());
  gate.Hold(Ack(2));
  gate.Release(1, sent.sink());
  EXPECT_EQ(sent.acks, (std::vector<int64_t>{1, 2}));
}

TEST(ReplyGateTest, SaysWhenMoreThanTheBoundWaitAndForgetsOnClear) {
  ReplyGate gate;
  gate.Start(0);
  gate.RecordAppended();
  for (size_t i = 0; i < ReplyGate::kMaxHeld; ++i) EXPECT_FALSE(gate.Hold(Ack(static_cast<int64_t>(i))));
  EXPECT_TRUE(gate.Hold(Ack(-1)));  // 4097 wait
  EXPECT_EQ(gate.held(), ReplyGate::kMaxHeld + 1);
  gate.Clear();
  Sent sent;
  gate.Release(1, sent.sink());
  EXPECT_TRUE(sent.acks.empty());
  EXPECT_TRUE(gate.AllDurable());
}

}  // namespace
}  // namespace hotfire::server
