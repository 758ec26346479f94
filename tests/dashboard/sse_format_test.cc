#include "hotfire/dashboard/sse_format.h"

#include "gtest/gtest.h"

namespace hotfire::dashboard {
namespace {

TEST(SseFormatTest, WritesIdEventAndDataEndedByABlankLine) {
  EXPECT_EQ(FormatSseEvent({7, "alarm", "{\"id\":3}"}), "id: 7\nevent: alarm\ndata: {\"id\":3}\n\n");
}

TEST(SseFormatTest, SplitsLineBreaksInDataSoNoPayloadEndsTheEventEarly) {
  EXPECT_EQ(FormatSseEvent({1, "x", "a\n\nb\r\nc"}), "id: 1\nevent: x\ndata: a\ndata: \ndata: b\ndata: \ndata: c\n\n");
}

TEST(SseFormatTest, DropsLineBreaksFromTheType) {
  EXPECT_EQ(FormatSseEvent({2, "a\nb", "d"}), "id: 2\nevent: ab\ndata: d\n\n");
}

TEST(SseFormatTest, CommentIsOneColonLine) { EXPECT_EQ(FormatSseComment("keep\nalive"), ": keepalive\n\n"); }

TEST(SseFormatTest, ParsesLastEventId) {
  EXPECT_EQ(*ParseLastEventId(""), 0u);
  EXPECT_EQ(*ParseLastEventId("42"), 42u);
  EXPECT_EQ(*ParseLastEventId("18446744073709551615"), 18446744073709551615u);
}

TEST(SseFormatTest, RefusesLastEventIdThatIsNotADecimalId) {
  for (const char* bad : {"-1", "4 2", "0x10", "18446744073709551616", "123456789012345678901", "abc"}) {
    absl::StatusOr<uint64_t> id = ParseLastEventId(bad);
    EXPECT_EQ(id.status().code(), absl::StatusCode::kInvalidArgument) << bad;
  }
  EXPECT_NE(ParseLastEventId("x").status().message().find("Last-Event-ID"), absl::string_view::npos);
}

}  // namespace
}  // namespace hotfire::dashboard
