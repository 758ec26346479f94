#include "hotfire/service/structured_log.h"

#include <unistd.h>

#include <cerrno>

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

void StructuredLog::Write(Level level, std::string_view event, std::initializer_list<LogField> fields) {
  if (level < min_level_) return;
  const std::string line = Format(level, event, fields, /*with_time=*/true);
  absl::MutexLock lock(&mu_);
  size_t done = 0;
  while (done < line.size()) {
    const ssize_t n = ::write(fd_, line.data() + done, line.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;  // the log must never take the service down
    done += static_cast<size_t>(n);
  }
}

}  // namespace hotfire::service
