// PwriteAll: pwrite(2) until every byte is written, for the journal's files (log_file.cc,
// commit_log.cc). Internal to hotfire::journal. Thread-safe as pwrite is (no shared offset).
#ifndef HOTFIRE_JOURNAL_SRC_PWRITE_ALL_H_
#define HOTFIRE_JOURNAL_SRC_PWRITE_ALL_H_

#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <string_view>

namespace hotfire::journal::internal {

// Writes `data` at `offset` of `fd`, retrying short writes and EINTR: 0, or the errno of the
// failure (EIO for a write that makes no progress).
inline int PwriteAll(int fd, std::string_view data, int64_t offset) {
  while (!data.empty()) {
    const ssize_t n = pwrite(fd, data.data(), data.size(), static_cast<off_t>(offset));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return errno;
    if (n == 0) return EIO;
    data.remove_prefix(static_cast<size_t>(n));
    offset += n;
  }
  return 0;
}

}  // namespace hotfire::journal::internal

#endif  // HOTFIRE_JOURNAL_SRC_PWRITE_ALL_H_
