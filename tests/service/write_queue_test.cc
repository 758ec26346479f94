#include "hotfire/service/write_queue.h"

#include <string>

#include "gtest/gtest.h"

namespace hotfire::service {
namespace {

const grpc::Status kBroken(grpc::StatusCode::UNAVAILABLE, "broken");

TEST(WriteQueueTest, TheFirstMessageIsWrittenAtOnceAndTheOthersWaitInOrder) {
  WriteQueue<std::string> q;
  EXPECT_TRUE(q.Push("a"));
  EXPECT_EQ(*q.in_flight(), "a");
  EXPECT_FALSE(q.Push("b"));
  EXPECT_FALSE(q.Push("c"));
  EXPECT_EQ(q.queued(), 2u);
  auto next = q.WriteDone(true, kBroken);
  EXPECT_TRUE(next.start_write);
  EXPECT_FALSE(next.finish);
  EXPECT_EQ(*q.in_flight(), "b");
  next = q.WriteDone(true, kBroken);
  EXPECT_TRUE(next.start_write);
  EXPECT_EQ(*q.in_flight(), "c");
  EXPECT_EQ(q.queued(), 0u);
  next = q.WriteDone(true, kBroken);
  EXPECT_FALSE(next.start_write);
  EXPECT_FALSE(next.finish);
  // Idle again: the next message goes straight out.
  EXPECT_TRUE(q.Push("d"));
  EXPECT_EQ(*q.in_flight(), "d");
}

TEST(WriteQueueTest, FinishWaitsForWhatIsQueuedThenCarriesTheRequestedStatus) {
  WriteQueue<std::string> q;
  q.Push("a");
  q.Push("b");
  EXPECT_FALSE(q.RequestFinish(grpc::Status(grpc::StatusCode::ABORTED, "taken over"), WriteQueue<std::string>::kKeepAll));
  EXPECT_FALSE(q.Push("late")) << "nothing is accepted once the stream is ending";
  EXPECT_EQ(q.queued(), 1u);
  auto next = q.WriteDone(true, kBroken);
  EXPECT_TRUE(next.start_write);
  EXPECT_EQ(*q.in_flight(), "b");
  EXPECT_FALSE(next.finish);
  next = q.WriteDone(true, kBroken);
  EXPECT_FALSE(next.start_write);
  ASSERT_TRUE(next.finish);
  EXPECT_EQ(next.status.error_code(), grpc::StatusCode::ABORTED);
  EXPECT_EQ(next.status.error_message(), "taken over");
}

TEST(WriteQueueTest, FinishWithNothingInFlightIsImmediateAndOnlyOnce) {
  WriteQueue<std::string> q;
  EXPECT_TRUE(q.RequestFinish(grpc::Status::OK, 0));
  EXPECT_FALSE(q.RequestFinish(grpc::Status(grpc::StatusCode::INTERNAL, "second"), 0));
  EXPECT_TRUE(q.finish_status().ok()) << "the first request's status is kept";
}

TEST(WriteQueueTest, DroppingKeepsOnlyTheNewestMessagesAsked) {
  WriteQueue<std::string> q;
  q.Push("in flight");
  for (const char* m : {"q1", "q2", "q3", "notice"}) q.Push(m);
  EXPECT_FALSE(q.RequestFinish(grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED, "too slow"), 1));
  EXPECT_EQ(q.queued(), 1u);
  auto next = q.WriteDone(true, kBroken);
  ASSERT_TRUE(next.start_write);
  EXPECT_EQ(*q.in_flight(), "notice");
  next = q.WriteDone(true, kBroken);
  ASSERT_TRUE(next.finish);
  EXPECT_EQ(next.status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
}

TEST(WriteQueueTest, ABrokenWriteDropsTheQueueAndFinishesWithTheBrokenStatus) {
  WriteQueue<std::string> q;
  q.Push("a");
  q.Push("b");
  const auto next = q.WriteDone(false, kBroken);
  EXPECT_FALSE(next.start_write);
  ASSERT_TRUE(next.finish);
  EXPECT_EQ(next.status.error_code(), grpc::StatusCode::UNAVAILABLE);
  EXPECT_EQ(q.queued(), 0u);
  EXPECT_FALSE(q.Push("c"));
}

TEST(WriteQueueTest, ABrokenWriteAfterAFinishRequestKeepsTheRequestedStatus) {
  WriteQueue<std::string> q;
  q.Push("a");
  q.RequestFinish(grpc::Status(grpc::StatusCode::ABORTED, "taken over"), WriteQueue<std::string>::kKeepAll);
  const auto next = q.WriteDone(false, kBroken);
  ASSERT_TRUE(next.finish);
  EXPECT_EQ(next.status.error_code(), grpc::StatusCode::ABORTED);
}

}  // namespace
}  // namespace hotfire::service
