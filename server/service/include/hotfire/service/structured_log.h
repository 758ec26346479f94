// StructuredLog: one JSON object per line for every session event (created, attached, resumed,
// taken over, armed, alarm, acknowledged, closed, expired, rejected batch) and for the server's
// own life (listening, draining, reloaded, lost on shutdown). Never per sample.
//
// Asynchronous and bounded, so that a slow or stuck stderr never stalls a session (lines are
// written from inside gRPC reactions and under a session's lock): Write formats the line, with
// its time, and queues it; one writer thread drains the queue to the fd, each line with whole
// write(2) calls, so lines never interleave. When the queue holds `max_queued_bytes`, a new line
// is dropped and counted, never waited for; after the next write the writer says so in the log
// itself ({"event":"log_lines_dropped","dropped":N,...}, "N lines dropped") and the drop
// observer (a Prometheus counter in hotfired) hears of each drop at once.
//
// Flush waits (bounded) until what was queued before it is written: hotfired flushes at exit, so
// a normal exit loses no line. The destructor flushes and stops the writer; it waits for a write
// in progress, so an fd that never accepts writes again blocks it (hotfired never destroys its
// log: gRPC's threads may write while main returns).
//
// Fields are strings or integers; keys are fixed by the caller. Thread-safe.
#ifndef HOTFIRE_SERVICE_STRUCTURED_LOG_H_
#define HOTFIRE_SERVICE_STRUCTURED_LOG_H_

#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <initializer_list>
#include <string>
#include <string_view>
#include <thread>
#include <variant>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"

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
  enum class Level { kDebug = 0, kInfo = 1, kWarning = 2, kError = 3 };
  // 4 MiB: some 20 000 lines of a typical 200 bytes, minutes of a busy server's log.
  static constexpr size_t kDefaultMaxQueuedBytes = size_t{4} << 20;

  // fd: where lines go (2: stderr; not closed). Lines below `min_level` are not logged (and not
  // counted as dropped). `max_queued_bytes`: the queue's bound (lines written not counted).
  explicit StructuredLog(int fd = 2, Level min_level = Level::kInfo, size_t max_queued_bytes = kDefaultMaxQueuedBytes);
  ~StructuredLog();
  StructuredLog(const StructuredLog&) = delete;
  StructuredLog& operator=(const StructuredLog&) = delete;

  // {"ts":"2026-12-15T01:02:03.456789Z","level":"info","event":"<event>", fields...}
  // Queues the line, or drops and counts it when the queue is full. Never waits for the fd.
  void Write(Level level, std::string_view event, std::initializer_list<LogField> fields) ABSL_LOCKS_EXCLUDED(mu_);
  void Info(std::string_view event, std::initializer_list<LogField> fields) { Write(Level::kInfo, event, fields); }
  void Warning(std::string_view event, std::initializer_list<LogField> fields) {
    Write(Level::kWarning, event, fields);
  }
  void Error(std::string_view event, std::initializer_list<LogField> fields) { Write(Level::kError, event, fields); }

  // Waits up to `timeout` until every line queued before the call, and the report of the drops
  // counted before it, is written (or failed to write: a log error is never fatal). True if so.
  bool Flush(absl::Duration timeout = absl::Seconds(5)) ABSL_LOCKS_EXCLUDED(mu_);

  // Lines dropped since the start (queue full).
  uint64_t dropped() const ABSL_LOCKS_EXCLUDED(mu_);
  // Called once per dropped line, on the writing thread, under the log's lock: must be quick
  // and must not log (a Prometheus Counter::Increment). Replaces the previous one.
  void SetDropObserver(std::function<void()> observer) ABSL_LOCKS_EXCLUDED(mu_);

  // The line Write would emit (for tests), without the timestamp when `with_time` is false.
  static std::string Format(Level level, std::string_view event, std::initializer_list<LogField> fields,
                            bool with_time);

 private:
  void WriterLoop() ABSL_LOCKS_EXCLUDED(mu_);
  void WriteAll(const std::string& line) const;  // on the writer thread only
  bool WriterHasWork() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    return !queue_.empty() || stop_ || dropped_ > dropped_reported_;
  }

  const int fd_;
  const Level min_level_;
  const size_t max_queued_bytes_;

  mutable absl::Mutex mu_;
  std::deque<std::string> queue_ ABSL_GUARDED_BY(mu_);
  size_t queued_bytes_ ABSL_GUARDED_BY(mu_) = 0;
  uint64_t queued_lines_ ABSL_GUARDED_BY(mu_) = 0;   // ever queued
  uint64_t written_lines_ ABSL_GUARDED_BY(mu_) = 0;  // of those, done (written or failed)
  uint64_t dropped_ ABSL_GUARDED_BY(mu_) = 0;
  uint64_t dropped_reported_ ABSL_GUARDED_BY(mu_) = 0;  // drops the log has reported
  bool stop_ ABSL_GUARDED_BY(mu_) = false;
  std::function<void()> drop_observer_ ABSL_GUARDED_BY(mu_);
  std::thread writer_;  // last: starts after everything it reads
};

}  // namespace hotfire::service

#endif  // HOTFIRE_SERVICE_STRUCTURED_LOG_H_
