#include "hotfire/service/structured_log.h"

#include <fcntl.h>
#include <unistd.h>

#include <cstdint>
#include <string>
#include <thread>

#include "absl/strings/numbers.h"
#include "absl/strings/str_split.h"
#include "absl/time/time.h"
#include "gtest/gtest.h"

namespace hotfire::service {
namespace {

// Everything readable from `fd` until EOF.
std::string ReadAll(int fd) {
  std::string text;
  char buffer[65536];
  for (;;) {
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n <= 0) break;
    text.append(buffer, static_cast<size_t>(n));
  }
  return text;
}

struct Pipe {
  Pipe() { EXPECT_EQ(::pipe(fds), 0); }
  ~Pipe() {
    CloseWrite();
    ::close(fds[0]);
  }
  void CloseWrite() {
    if (fds[1] >= 0) ::close(fds[1]);
    fds[1] = -1;
  }
  int fds[2] = {-1, -1};
};

// The value of the integer field `key` in a JSON line (or -1).
int64_t IntField(const std::string& line, const std::string& key) {
  const std::string needle = "\"" + key + "\":";
  const size_t at = line.find(needle);
  if (at == std::string::npos) return -1;
  size_t end = at + needle.size();
  while (end < line.size() && line[end] >= '0' && line[end] <= '9') ++end;
  int64_t value = -1;
  if (!absl::SimpleAtoi(line.substr(at + needle.size(), end - at - needle.size()), &value)) return -1;
  return value;
}

TEST(StructuredLogTest, FormatsOneJsonObjectPerLine) {
  EXPECT_EQ(StructuredLog::Format(StructuredLog::Level::kWarning, "batch_rejected",
                                  {{"session", "s-1"}, {"samples", 3}, {"consumed", true}, {"why", "a\"b\n"}},
                                  /*with_time=*/false),
            "{\"level\":\"warning\",\"event\":\"batch_rejected\",\"session\":\"s-1\",\"samples\":3,\"consumed\":true,"
            "\"why\":\"a\\\"b\\n\"}\n");
}

TEST(StructuredLogTest, WritesEveryLineInOrderAndFlushes) {
  Pipe pipe;
  std::string text;
  std::thread reader([&] { text = ReadAll(pipe.fds[0]); });
  {
    StructuredLog log(pipe.fds[1]);
    for (int i = 0; i < 1000; ++i) log.Info("line", {{"i", i}});
    log.Write(StructuredLog::Level::kDebug, "below_min_level", {});
    EXPECT_TRUE(log.Flush());
    EXPECT_EQ(log.dropped(), 0u);
  }
  pipe.CloseWrite();
  reader.join();
  const std::vector<std::string> lines = absl::StrSplit(text, '\n', absl::SkipEmpty());
  ASSERT_EQ(lines.size(), 1000u);
  for (int i = 0; i < 1000; ++i) {
    EXPECT_EQ(IntField(lines[i], "i"), i) << lines[i];
    EXPECT_EQ(lines[i].find("{\"ts\":\""), 0u) << lines[i];
  }
}

// A stderr nobody reads: the writer blocks in write(2), callers do not (this test would hang if
// they did), the queue fills, and every line is either written or counted as dropped.
TEST(StructuredLogTest, ABlockedWriterNeverBlocksCallersAndCountsEveryDrop) {
  Pipe pipe;
  const std::string padding(150, 'x');
  const std::string one = StructuredLog::Format(StructuredLog::Level::kInfo, "line", {{"i", 0}, {"pad", padding}},
                                                true);
  // The pipe is full before the log starts: its writer blocks in its first write(2) (a write of
  // at most PIPE_BUF bytes waits for room for all of it).
  const std::string filler = "{\"event\":\"filler\"}\n";
  ASSERT_EQ(::fcntl(pipe.fds[1], F_SETFL, O_NONBLOCK), 0);
  while (::write(pipe.fds[1], filler.data(), filler.size()) > 0) {
  }
  ASSERT_EQ(::fcntl(pipe.fds[1], F_SETFL, 0), 0);
  constexpr int kLines = 5000;
  StructuredLog log(pipe.fds[1], StructuredLog::Level::kInfo, /*max_queued_bytes=*/20 * one.size());
  int64_t observed_drops = 0;
  log.SetDropObserver([&observed_drops] { ++observed_drops; });
  for (int i = 0; i < kLines; ++i) log.Info("line", {{"i", i}, {"pad", padding}});
  const uint64_t dropped = log.dropped();
  // At most 20 lines queued and one batch of at most 20 taken by the blocked writer: the rest dropped.
  EXPECT_GE(dropped, static_cast<uint64_t>(kLines - 40));
  EXPECT_EQ(observed_drops, static_cast<int64_t>(dropped));
  // Nobody reads: a flush cannot finish, and says so.
  EXPECT_FALSE(log.Flush(absl::Milliseconds(20)));

  std::string text;
  std::thread reader([&] { text = ReadAll(pipe.fds[0]); });
  EXPECT_TRUE(log.Flush(absl::Seconds(60)));
  log.SetDropObserver(nullptr);
  pipe.CloseWrite();
  reader.join();

  int64_t written = 0;
  int64_t reported = 0;
  int64_t last_i = -1;
  int64_t last_total = 0;
  for (const absl::string_view view : absl::StrSplit(text, '\n', absl::SkipEmpty())) {
    const std::string line(view);
    if (line.find("\"event\":\"line\"") != std::string::npos) {
      ++written;
      const int64_t i = IntField(line, "i");
      EXPECT_GT(i, last_i) << "lines out of order";
      last_i = i;
    } else if (line == "{\"event\":\"filler\"}") {
      continue;
    } else if (line.find("\"event\":\"log_lines_dropped\"") != std::string::npos) {
      reported += IntField(line, "dropped");
      last_total = IntField(line, "dropped_total");
      EXPECT_NE(line.find(" lines dropped: the log's queue was full ("), std::string::npos) << line;
    } else {
      ADD_FAILURE() << "unexpected line: " << line;
    }
  }
  EXPECT_EQ(written + static_cast<int64_t>(dropped), kLines);
  EXPECT_EQ(reported, static_cast<int64_t>(dropped));
  EXPECT_EQ(last_total, static_cast<int64_t>(dropped));
}

}  // namespace
}  // namespace hotfire::service
