#include "hotfire/service/structured_log.h"

#include <unistd.h>

#include <cerrno>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"

namespace hotfire::service {

namespace {

void AppendJsonString(std::string* out, std::string_view s) {
  out->push_back('"');
  for (unsigned char c : s) {
    switch (c) {
      case '"': out->append("\\\""); break;
      case '\\': out->append("\\\\"); break;
      case '\n': out->append("\\n"); break;
      case '\r': out->append("\\r"); break;
      case '\t': out->append("\\t"); break;
      default:
        if (c < 0x20) {
          absl::StrAppendFormat(out, "\\u%04x", c);
        } else {
          out->push_back(static_cast<char>(c));
        }
    }
  }
  out->push_back('"');
}

std::string_view LevelName(StructuredLog::Level level) {
  switch (level) {
    case StructuredLog::Level::kDebug: return "debug";
    case StructuredLog::Level::kInfo: return "info";
    case StructuredLog::Level::kWarning: return "warning";
    case StructuredLog::Level::kError: return "error";
  }
  return "info";
}

}  // namespace

std::string StructuredLog::Format(Level level, std::string_view event, std::initializer_list<LogField> fields,
                                  bool with_time) {
  std::string line = "{";
  if (with_time) {
    absl::StrAppend(&line, "\"ts\":\"", absl::FormatTime("%Y-%m-%dT%H:%M:%E6SZ", absl::Now(), absl::UTCTimeZone()),
                    "\",");
  }
  absl::StrAppend(&line, "\"level\":\"", std::string(LevelName(level)), "\",\"event\":");
  AppendJsonString(&line, event);
  for (const LogField& field : fields) {
    line.push_back(',');
    AppendJsonString(&line, field.key);
    line.push_back(':');
    if (const auto* s = std::get_if<std::string>(&field.value)) {
      AppendJsonString(&line, *s);
    } else if (const auto* i = std::get_if<int64_t>(&field.value)) {
      absl::StrAppend(&line, *i);
    } else {
      line.append(std::get<bool>(field.value) ? "true" : "false");
    }
  }
  line.append("}\n");
  return line;
}

StructuredLog::StructuredLog(int fd, Level min_level, size_t max_queued_bytes)
    : fd_(fd), min_level_(min_level), max_queued_bytes_(max_queued_bytes), writer_([this] { WriterLoop(); }) {}

StructuredLog::~StructuredLog() {
  (void)Flush();
  {
    absl::MutexLock lock(&mu_);
    stop_ = true;
  }
  writer_.join();
}

void StructuredLog::Write(Level level, std::string_view event, std::initializer_list<LogField> fields) {
  if (level < min_level_) return;
  std::string line = Format(level, event, fields, /*with_time=*/true);
  absl::MutexLock lock(&mu_);
  if (queued_bytes_ + line.size() > max_queued_bytes_) {
    ++dropped_;
    if (drop_observer_) drop_observer_();
    return;
  }
  queued_bytes_ += line.size();
  ++queued_lines_;
  queue_.push_back(std::move(line));
}

bool StructuredLog::Flush(absl::Duration timeout) {
  absl::MutexLock lock(&mu_);
  const uint64_t lines = queued_lines_;
  const uint64_t drops = dropped_;
  auto done = [this, lines, drops]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    return written_lines_ >= lines && dropped_reported_ >= drops;
  };
  return mu_.AwaitWithTimeout(absl::Condition(&done), timeout);
}

uint64_t StructuredLog::dropped() const {
  absl::MutexLock lock(&mu_);
  return dropped_;
}

void StructuredLog::SetDropObserver(std::function<void()> observer) {
  absl::MutexLock lock(&mu_);
  drop_observer_ = std::move(observer);
}

void StructuredLog::WriteAll(const std::string& line) const {
  size_t done = 0;
  while (done < line.size()) {
    const ssize_t n = ::write(fd_, line.data() + done, line.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;  // the log must never take the service down
    done += static_cast<size_t>(n);
  }
}

void StructuredLog::WriterLoop() {
  std::deque<std::string> lines;
  for (;;) {
    uint64_t drops = 0;
    uint64_t reported = 0;
    {
      absl::MutexLock lock(&mu_);
      mu_.Await(absl::Condition(this, &StructuredLog::WriterHasWork));
      if (queue_.empty() && dropped_ == dropped_reported_) return;  // stop_, with nothing left
      lines.swap(queue_);
      queued_bytes_ = 0;
      drops = dropped_;
      reported = dropped_reported_;
    }
    // Outside the lock: Write never waits for the fd.
    for (const std::string& line : lines) WriteAll(line);
    if (drops > reported) {
      const uint64_t now_dropped = drops - reported;
      WriteAll(Format(Level::kWarning, "log_lines_dropped",
                      {{"dropped", now_dropped},
                       {"dropped_total", drops},
                       {"message", absl::StrCat(now_dropped, " lines dropped: the log's queue was full (",
                                                max_queued_bytes_, " bytes)")}},
                      /*with_time=*/true));
    }
    absl::MutexLock lock(&mu_);
    written_lines_ += lines.size();
    dropped_reported_ = drops;
    lines.clear();
  }
}

}  // namespace hotfire::service
