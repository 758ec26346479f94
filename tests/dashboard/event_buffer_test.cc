#include "hotfire/dashboard/event_buffer.h"

#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"

namespace hotfire::dashboard {
namespace {

std::vector<uint64_t> Ids(const EventBuffer::Read& read) {
  std::vector<uint64_t> ids;
  for (const SseEvent& e : read.events) ids.push_back(e.id);
  return ids;
}

TEST(EventBufferTest, NumbersEventsFromOne) {
  EventBuffer buffer(10, 1 << 20);
  EXPECT_EQ(buffer.Append("a", "1"), 1u);
  EXPECT_EQ(buffer.Append("b", "2"), 2u);
  EXPECT_EQ(buffer.last_id(), 2u);
  EXPECT_EQ(buffer.oldest_id(), 1u);
}

TEST(EventBufferTest, ResumingAfterLastEventIdLosesAndDoublesNothing) {
  EventBuffer buffer(100, 1 << 20);
  for (int i = 1; i <= 7; ++i) buffer.Append("outputs", absl::StrCat(i));
  // A browser that read 1..3 and reconnects with Last-Event-ID 3, reading 2 at a time.
  std::vector<uint64_t> seen = {1, 2, 3};
  uint64_t cursor = 3;
  for (;;) {
    EventBuffer::Read read = buffer.ReadAfter(cursor, 2, absl::ZeroDuration());
    ASSERT_FALSE(read.gap);
    if (read.events.empty()) break;
    for (const SseEvent& e : read.events) {
      EXPECT_EQ(e.data, absl::StrCat(e.id));
      seen.push_back(e.id);
    }
    cursor = read.events.back().id;
  }
  EXPECT_EQ(seen, (std::vector<uint64_t>{1, 2, 3, 4, 5, 6, 7}));
}

TEST(EventBufferTest, ReportsGapWhenTheResumePointWasDropped) {
  EventBuffer buffer(3, 1 << 20);
  for (int i = 1; i <= 6; ++i) buffer.Append("x", "y");
  EXPECT_EQ(buffer.oldest_id(), 4u);  // 4, 5, 6 held
  EXPECT_TRUE(buffer.ReadAfter(2, 10, absl::ZeroDuration()).gap);  // 3 is gone
  EventBuffer::Read exact = buffer.ReadAfter(3, 10, absl::ZeroDuration());  // 4 is the oldest held
  EXPECT_FALSE(exact.gap);
  EXPECT_EQ(Ids(exact), (std::vector<uint64_t>{4, 5, 6}));
}

TEST(EventBufferTest, ReportsGapForAnIdItNeverGave) {
  EventBuffer buffer(10, 1 << 20);
  buffer.Append("x", "y");
  EXPECT_TRUE(buffer.ReadAfter(5, 10, absl::ZeroDuration()).gap);  // e.g. a restarted dashboard
}

TEST(EventBufferTest, ByteLimitDropsTheOldestButKeepsTheNewest) {
  EventBuffer buffer(100, 10);                 // type + data bytes
  buffer.Append("t", "1234");                  // 5 bytes
  buffer.Append("t", "1234");                  // 10
  EXPECT_EQ(buffer.oldest_id(), 1u);
  buffer.Append("t", "12");                    // 13 > 10: the first goes
  EXPECT_EQ(buffer.oldest_id(), 2u);
  EXPECT_EQ(buffer.bytes(), 8u);
  buffer.Append("t", std::string(50, 'x'));    // alone larger than the limit: kept alone
  EXPECT_EQ(buffer.oldest_id(), 4u);
  EXPECT_EQ(buffer.bytes(), 51u);
}

TEST(EventBufferTest, ClosedIsReportedOnlyWithTheLastEvent) {
  EventBuffer buffer(10, 1 << 20);
  buffer.Append("a", "1");
  buffer.Append("end", "{}");
  buffer.Close();
  EventBuffer::Read first = buffer.ReadAfter(0, 1, absl::ZeroDuration());
  EXPECT_EQ(Ids(first), (std::vector<uint64_t>{1}));
  EXPECT_FALSE(first.closed);  // event 2 is still to read
  EventBuffer::Read rest = buffer.ReadAfter(1, 10, absl::ZeroDuration());
  EXPECT_EQ(Ids(rest), (std::vector<uint64_t>{2}));
  EXPECT_TRUE(rest.closed);
}

TEST(EventBufferTest, AWaitingReaderGetsTheEventAppendedByAnotherThread) {
  EventBuffer buffer(10, 1 << 20);
  std::thread writer([&buffer] { buffer.Append("alarm", "{\"id\":1}"); });
  EventBuffer::Read read = buffer.ReadAfter(0, 10, absl::InfiniteDuration());
  writer.join();
  ASSERT_EQ(read.events.size(), 1u);
  EXPECT_EQ(read.events[0].type, "alarm");
  EXPECT_EQ(read.events[0].data, "{\"id\":1}");
}

}  // namespace
}  // namespace hotfire::dashboard
