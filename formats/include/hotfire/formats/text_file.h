// Text files read whole, and written atomically: the temporary file `<path>.tmp.<pid>` is written
// beside the target and renamed onto it on Commit, so a reader never sees a partial file and a
// failure (or a writer destroyed without Commit) leaves nothing behind but what was there before.
//
// Errors come from errno: NotFoundError when a directory or file does not exist,
// PermissionDeniedError, ... with a message naming the path. No fsync: atomic against concurrent
// readers and failed writes, not against a power cut.
//
// AtomicTextFile is movable, not copyable, and not thread-safe; the functions are thread-compatible.
#ifndef HOTFIRE_FORMATS_TEXT_FILE_H_
#define HOTFIRE_FORMATS_TEXT_FILE_H_

#include <cstdio>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace hotfire::formats {

// The whole content of a file, bytes as they are.
absl::StatusOr<std::string> ReadTextFile(const std::string& path);

class AtomicTextFile {
 public:
  // Creates (truncates) `<path>.tmp.<pid>`.
  static absl::StatusOr<AtomicTextFile> Create(const std::string& path);

  AtomicTextFile(AtomicTextFile&& other) noexcept;
  AtomicTextFile& operator=(AtomicTextFile&& other) noexcept;
  AtomicTextFile(const AtomicTextFile&) = delete;
  AtomicTextFile& operator=(const AtomicTextFile&) = delete;
  ~AtomicTextFile();  // without a successful Commit: closes and removes the temporary file

  // Buffered write. The first error is kept and returned by Commit; later writes are dropped.
  void Write(std::string_view text);
  // Flushes, closes and renames the temporary file onto the target. On any error the temporary
  // file is removed. Calling it twice is a FailedPreconditionError.
  absl::Status Commit();

  // Closes and removes the temporary file now; later Writes are dropped, Commit fails.
  void Abandon();

  const std::string& path() const { return path_; }
  const std::string& temp_path() const { return temp_path_; }

 private:
  AtomicTextFile(std::string path, std::string temp_path, std::FILE* file);

  std::string path_;
  std::string temp_path_;
  std::FILE* file_ = nullptr;
  int write_errno_ = 0;  // first failed write
  bool done_ = false;    // committed or discarded
};

// Writes `contents` to `path` through an AtomicTextFile.
absl::Status WriteTextFileAtomically(const std::string& path, std::string_view contents);

}  // namespace hotfire::formats

#endif  // HOTFIRE_FORMATS_TEXT_FILE_H_
