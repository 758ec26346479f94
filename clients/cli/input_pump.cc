#include "input_pump.h"

#include <poll.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace hotfire::cli {

InputPump::Event InputPump::Next(std::string* chunk, std::string* error) {
  chunk->clear();
  pollfd p{};
  p.fd = fd_;
  p.events = POLLIN;
  const int timeout_ms = static_cast<int>(absl::ToInt64Milliseconds(pause_));
  const int ready = ::poll(&p, 1, timeout_ms);
  if (ready == 0 || (ready < 0 && errno == EINTR)) return Event::kPause;
  if (ready < 0) {
    *error = std::strerror(errno);
    return Event::kError;
  }
  // POLLHUP with data still buffered: read it first; read() answers 0 once it is all taken.
  chunk->resize(max_chunk_bytes_);
  const ssize_t n = ::read(fd_, chunk->data(), chunk->size());
  if (n < 0) {
    chunk->clear();
    if (errno == EINTR || errno == EAGAIN) return Event::kPause;
    *error = std::strerror(errno);
    return Event::kError;
  }
  chunk->resize(static_cast<size_t>(n));
  return n == 0 ? Event::kEnd : Event::kData;
}

}  // namespace hotfire::cli
