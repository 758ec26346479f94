// StructuredLog: one JSON object per line for every session event (created, attached, resumed,
// taken over, armed, alarm, acknowledged, closed, expired, rejected batch) and for the server's
// own life (listening, draining, reloaded, lost on shutdown). Never per sample.
//
// Fields are strings or integers; keys are fixed by the caller. Lines are written whole with one
// write(2) each, so concurrent writers never interleave. Thread-safe.
#ifndef HOTFIRE_SERVICE_STRUCTURED_LOG_H_
#define HOTFIRE_SERVICE_STRUCTURED_LOG_H_

#include <cstdint>
#include <initializer_list>
#include <string>
#include <string_view>
#include <variant>

#include "absl/synchronization/mutex.h"

namespace hotfire::service {

struct LogField {
  LogField(std::string_view k, std::string_view v) : key(k), value(std::string(v)) {}
  LogField(std::string_view k, const std::string& v) : key(k), value(v) {}
  LogField(std::string_view k, const char* v) : key(k), value(std::string(v)) {}
  LogField(std::string_view k, int64_t v) : key(k), value(v) {}
  LogField(std::string_view k, int v) : key(k), value(int64_t{v}) {}
  LogField(std::string_view k, uint64_t v) : key(k), value(static_cast<int64_t>(v)) {}
  LogField(std::string_view k, bool v) : key(k), value(v) {}
  std::string_view key;
  std::variant<std::string, int64_t, bool> value;
};

class StructuredLog {
 public:
  // fd: where lines go (2: stderr). Lines below `min_level` are dropped.
  enum class Level { kDebug = 0, kInfo = 1, kWarning = 2, kError = 3 };
  explicit StructuredLog(int fd = 2, Level min_level = Level::kInfo) : fd_(fd), min_level_(min_level) {}

  // {"ts":"2026-12-15T01:02:03.456789Z","level":"info","event":"<event>", fields...}
  void Write(Level level, std::string_view event, std::initializer_list<LogField> fields);
  void Info(std::string_view event, std::initializer_list<LogField> fields) { Write(Level::kInfo, event, fields); }
  void Warning(std::string_view event, std::initializer_list<LogField> fields) {
    Write(Level::kWarning, event, fields);
  }
  void Error(std::string_view event, std::initializer_list<LogField> fields) { Write(Level::kError, event, fields); }

  // The line Write would emit (for tests), without the timestamp when `with_time` is false.
  static std::string Format(Level level, std::string_view event, std::initializer_list<LogField> fields,
                            bool with_time);

 private:
  const int fd_;
  const Level min_level_;
  absl::Mutex mu_;
};

}  // namespace hotfire::service

#endif  // HOTFIRE_SERVICE_STRUCTURED_LOG_H_
