#include "hotfire/formats/text_file.h"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <utility>

#include "absl/strings/str_cat.h"

namespace hotfire::formats {

absl::StatusOr<std::string> ReadTextFile(const std::string& path) {
  std::FILE* file = std::fopen(path.c_str(), "rb");
  if (file == nullptr) {
    return absl::ErrnoToStatus(errno, absl::StrCat("cannot open '", path, "'"));
  }
  std::string contents;
  char buffer[1 << 16];
  size_t n = 0;
  while ((n = std::fread(buffer, 1, sizeof(buffer), file)) > 0) contents.append(buffer, n);
  const bool failed = std::ferror(file) != 0;
  const int read_errno = errno;
  std::fclose(file);
  if (failed) return absl::ErrnoToStatus(read_errno, absl::StrCat("cannot read '", path, "'"));
  return contents;
}

absl::StatusOr<AtomicTextFile> AtomicTextFile::Create(const std::string& path) {
  std::string temp_path = absl::StrCat(path, ".tmp.", static_cast<long>(::getpid()));
  std::FILE* file = std::fopen(temp_path.c_str(), "wb");
  if (file == nullptr) {
    return absl::ErrnoToStatus(
        errno, absl::StrCat("cannot create temporary file '", temp_path, "' for '", path, "'"));
  }
  return AtomicTextFile(path, std::move(temp_path), file);
}

AtomicTextFile::AtomicTextFile(std::string path, std::string temp_path, std::FILE* file)
    : path_(std::move(path)), temp_path_(std::move(temp_path)), file_(file) {}

AtomicTextFile::AtomicTextFile(AtomicTextFile&& other) noexcept
    : path_(std::move(other.path_)),
      temp_path_(std::move(other.temp_path_)),
      file_(std::exchange(other.file_, nullptr)),
      write_errno_(other.write_errno_),
      done_(std::exchange(other.done_, true)) {}

AtomicTextFile& AtomicTextFile::operator=(AtomicTextFile&& other) noexcept {
  if (this != &other) {
    Abandon();
    path_ = std::move(other.path_);
    temp_path_ = std::move(other.temp_path_);
    file_ = std::exchange(other.file_, nullptr);
    write_errno_ = other.write_errno_;
    done_ = std::exchange(other.done_, true);
  }
  return *this;
}

AtomicTextFile::~AtomicTextFile() { Abandon(); }

void AtomicTextFile::Abandon() {
  if (done_) return;
  done_ = true;
  if (file_ != nullptr) std::fclose(std::exchange(file_, nullptr));
  std::remove(temp_path_.c_str());
}

void AtomicTextFile::Write(std::string_view text) {
  if (done_ || write_errno_ != 0 || text.empty()) return;
  errno = 0;
  if (std::fwrite(text.data(), 1, text.size(), file_) != text.size()) {
    write_errno_ = errno != 0 ? errno : EIO;
  }
}

absl::Status AtomicTextFile::Commit() {
  if (done_) {
    return absl::FailedPreconditionError(
        absl::StrCat("'", path_, "' was already committed or discarded"));
  }
  int error = write_errno_;
  if (error == 0 && std::fflush(file_) != 0) error = errno;
  if (std::fclose(std::exchange(file_, nullptr)) != 0 && error == 0) error = errno;
  if (error == 0 && std::rename(temp_path_.c_str(), path_.c_str()) != 0) {
    const int rename_errno = errno;
    Abandon();
    return absl::ErrnoToStatus(rename_errno, absl::StrCat("cannot rename '", temp_path_,
                                                          "' onto '", path_, "'"));
  }
  if (error != 0) {
    Abandon();
    return absl::ErrnoToStatus(error, absl::StrCat("cannot write '", temp_path_, "'"));
  }
  done_ = true;
  return absl::OkStatus();
}

absl::Status WriteTextFileAtomically(const std::string& path, std::string_view contents) {
  absl::StatusOr<AtomicTextFile> file = AtomicTextFile::Create(path);
  if (!file.ok()) return file.status();
  file->Write(contents);
  return file->Commit();
}

}  // namespace hotfire::formats
