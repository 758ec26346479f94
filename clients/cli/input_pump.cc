#include "input_pump.h"

#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstring>

namespace hotfire::cli {

InputPump::Event InputPump::Next(absl::Duration wait, std::string* chunk, std::string* error) {
  chunk->clear();
  pollfd p{};
  p.fd = fd_;
  p.events = POLLIN;
  int timeout_ms = -1;
  if (wait != absl::InfiniteDuration()) {
    timeout_ms = static_cast<int>(std::clamp<int64_t>(absl::ToInt64Milliseconds(absl::Ceil(wait, absl::Milliseconds(1))),
                                                      0, 3'600'000));
  }
  const int ready = ::poll(&p, 1, timeout_ms);
  if (ready == 0 || (ready < 0 && errno == EINTR)) return Event::kQuiet;
  if (ready < 0) {
    *error = std::strerror(errno);
    return Event::kError;
  }
  // POLLHUP with data still buffered: read it first; read() answers 0 once it is all taken.
  chunk->resize(max_chunk_bytes_);
  const ssize_t n = ::read(fd_, chunk->data(), chunk->size());
  if (n < 0) {
    chunk->clear();
    if (errno == EINTR || errno == EAGAIN) return Event::kQuiet;
    *error = std::strerror(errno);
    return Event::kError;
  }
  chunk->resize(static_cast<size_t>(n));
  return n == 0 ? Event::kEnd : Event::kData;
}

}  // namespace hotfire::cli
