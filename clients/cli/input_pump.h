// InputPump: reads a file descriptor (a pipe from a DAQ program, a terminal, a file) as its
// bytes arrive, and tells the caller apart data, a quiet input and its end. `hotfire stream`
// waits for input only as long as the oldest sample it holds may still wait, so that alarms
// stay live at any sample rate instead of waiting for a batch to fill.
//
// Next(wait) waits with poll(2) for at most `wait` and answers kData (bytes in `chunk`, at most
// max_chunk_bytes), kQuiet (nothing arrived within `wait`), kEnd (end of file) or kError
// (errno's text in `error`). EINTR is kQuiet, so a signal handler's flag is seen within one call.
//
// Not thread-safe; the descriptor stays open (the caller owns it).
#ifndef HOTFIRE_CLIENTS_CLI_INPUT_PUMP_H_
#define HOTFIRE_CLIENTS_CLI_INPUT_PUMP_H_

#include <cstddef>
#include <string>

#include "absl/time/time.h"

namespace hotfire::cli {

class InputPump {
 public:
  enum class Event { kData, kQuiet, kEnd, kError };

  explicit InputPump(int fd, size_t max_chunk_bytes = 1 << 16) : fd_(fd), max_chunk_bytes_(max_chunk_bytes) {}

  // `wait` is rounded up to whole milliseconds; absl::InfiniteDuration() waits for input.
  Event Next(absl::Duration wait, std::string* chunk, std::string* error);

 private:
  const int fd_;
  const size_t max_chunk_bytes_;
};

}  // namespace hotfire::cli

#endif  // HOTFIRE_CLIENTS_CLI_INPUT_PUMP_H_
