// InputPump: reads a file descriptor (a pipe from a DAQ program, a terminal, a file) as its
// bytes arrive, and tells the caller apart data, a pause in the input and its end. `hotfire
// stream` sends what it has parsed whenever the input pauses, so that alarms stay live at slow
// sample rates instead of waiting for a batch to fill.
//
// Next() waits with poll(2) for at most `pause` and answers kData (bytes in `chunk`, at most
// max_chunk_bytes), kPause (nothing arrived for `pause`), kEnd (end of file) or kError (errno's
// text in `error`). EINTR is a pause, so a signal handler's flag is seen within one call.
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
  enum class Event { kData, kPause, kEnd, kError };

  InputPump(int fd, absl::Duration pause, size_t max_chunk_bytes = 1 << 16)
      : fd_(fd), pause_(pause), max_chunk_bytes_(max_chunk_bytes) {}

  Event Next(std::string* chunk, std::string* error);

 private:
  const int fd_;
  const absl::Duration pause_;
  const size_t max_chunk_bytes_;
};

}  // namespace hotfire::cli

#endif  // HOTFIRE_CLIENTS_CLI_INPUT_PUMP_H_
