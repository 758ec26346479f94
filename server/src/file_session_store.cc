#include "hotfire/server/file_session_store.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <system_error>
#include <utility>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "hotfire/journal/record_codec.h"
#include "hotfire/server/proto_time.h"
#include "hotfire/server/session_registry.h"

namespace hotfire::server {
namespace {

constexpr char kLogSuffix[] = ".log";

}  // namespace

struct FileSessionStore::Writer {
  absl::Mutex mu;
  std::unique_ptr<journal::LogWriter> log ABSL_GUARDED_BY(mu);
};

// What a session holds: appends serialised records; the store syncs it on the interval policy.
class FileSessionStore::FileJournal final : public SessionJournal {
 public:
  FileJournal(FileSessionStore* store, std::shared_ptr<Writer> writer)
      : store_(store), writer_(std::move(writer)) {}

  absl::Status Append(const v1::SessionLogRecord& record) override {
    const std::string payload = record.SerializeAsString();
    absl::Status status;
    {
      absl::MutexLock lock(&writer_->mu);
      status = writer_->log->Append(payload);
    }
    store_->CountAppend(status, static_cast<int64_t>(payload.size()));
    return status;
  }

 private:
  FileSessionStore* const store_;
  const std::shared_ptr<Writer> writer_;
};

absl::StatusOr<std::unique_ptr<FileSessionStore>> FileSessionStore::Create(const std::string& data_dir,
                                                                         journal::FsyncPolicy policy) {
  absl::StatusOr<journal::DataDirLock> lock = journal::DataDirLock::Acquire(data_dir);
  if (!lock.ok()) return lock.status();
  const std::string sessions = data_dir + "/sessions";
  std::error_code error;
  std::filesystem::create_directories(sessions, error);
  if (error) {
    return absl::FailedPreconditionError(
        absl::StrCat("--data_dir ", data_dir, ": cannot make ", sessions, ": ", error.message()));
  }
  if (absl::Status s = journal::FsyncDirectory(data_dir); !s.ok()) return s;
  return std::unique_ptr<FileSessionStore>(new FileSessionStore(data_dir, policy, *std::move(lock)));
}

FileSessionStore::FileSessionStore(std::string data_dir, journal::FsyncPolicy policy, journal::DataDirLock lock)
    : data_dir_(std::move(data_dir)),
      sessions_dir_(data_dir_ + "/sessions"),
      policy_(policy),
      lock_(std::move(lock)) {}

FileSessionStore::~FileSessionStore() = default;

std::string FileSessionStore::LogPath(const std::string& session_id) const {
  return absl::StrCat(sessions_dir_, "/", session_id, kLogSuffix);
}

std::unique_ptr<SessionJournal> FileSessionStore::Track(std::unique_ptr<journal::LogWriter> log) {
  auto writer = std::make_shared<Writer>();
  {
    absl::MutexLock lock(&writer->mu);
    writer->log = std::move(log);
  }
  {
    absl::MutexLock lock(&mu_);
    writers_.erase(std::remove_if(writers_.begin(), writers_.end(), [](const auto& w) { return w.expired(); }),
                   writers_.end());
    writers_.push_back(writer);
  }
  return std::make_unique<FileJournal>(this, std::move(writer));
}

void FileSessionStore::CountAppend(const absl::Status& status, int64_t bytes) {
  absl::MutexLock lock(&mu_);
  failing_ = !status.ok();
  if (status.ok()) {
    ++stats_.records_appended;
    stats_.bytes_appended += bytes;
  } else {
    ++stats_.append_errors;
  }
}

absl::StatusOr<std::unique_ptr<SessionJournal>> FileSessionStore::Open(const std::string& session_id,
                                                                       const v1::SessionLogRecord& create) {
  // Session ids come from the registry ("s-<hex>-<hex>"); anything else would be a bug, and a
  // '/' in it must never reach the file system.
  if (!SessionRegistry::BootIdOf(session_id).has_value()) {
    return absl::InternalError(absl::StrCat("session store: '", session_id, "' is not a session id"));
  }
  absl::StatusOr<std::unique_ptr<journal::LogWriter>> log = journal::LogWriter::Create(LogPath(session_id), policy_);
  if (!log.ok()) {
    CountAppend(log.status(), 0);
    return log.status();
  }
  const std::string payload = create.SerializeAsString();
  absl::Status status = (*log)->Append(payload);
  if (status.ok() && policy_.mode != journal::FsyncMode::kNone) status = (*log)->Sync();
  CountAppend(status, static_cast<int64_t>(payload.size()));
  if (!status.ok()) {
    log->reset();
    std::error_code ignored;
    std::filesystem::remove(LogPath(session_id), ignored);
    return status;
  }
  return Track(*std::move(log));
}

void FileSessionStore::Forget(const std::string& session_id) {
  if (!SessionRegistry::BootIdOf(session_id).has_value()) return;
  std::error_code ignored;
  std::filesystem::remove(LogPath(session_id), ignored);
}

std::vector<std::string> FileSessionStore::LogPaths() const {
  std::vector<std::string> paths;
  std::error_code error;
  for (const auto& entry : std::filesystem::directory_iterator(sessions_dir_, error)) {
    if (absl::EndsWith(entry.path().filename().string(), kLogSuffix)) paths.push_back(entry.path().string());
  }
  std::sort(paths.begin(), paths.end());
  return paths;
}

absl::StatusOr<FileSessionStore::RecoveredLog> FileSessionStore::Read(const std::string& path) {
  const auto set_aside = [&](absl::string_view why) {
    std::error_code ignored;
    std::filesystem::rename(path, path + ".unreadable", ignored);
    return absl::DataLossError(absl::StrCat(path, ": ", why, " (moved to ", path, ".unreadable)"));
  };
  const std::string name = std::filesystem::path(path).filename().string();
  const std::string session_id = name.substr(0, name.size() - std::strlen(kLogSuffix));
  if (!SessionRegistry::BootIdOf(session_id).has_value()) return set_aside("the file name is not a session id");
  absl::StatusOr<journal::DecodedLog> decoded = journal::ReadLog(path, kMaxLogBytes);
  if (!decoded.ok()) return set_aside(decoded.status().message());
  RecoveredLog log;
  log.session_id = session_id;
  log.path = path;
  log.tail_problem = decoded->tail_problem;
  int64_t good_bytes = decoded->good_bytes;
  // A frame whose checksum holds but whose payload does not parse ends the log there too.
  int64_t offset = journal::kFileHeaderBytes;
  log.records.reserve(decoded->records.size());
  for (size_t i = 0; i < decoded->records.size(); ++i) {
    v1::SessionLogRecord& record = log.records.emplace_back();
    if (!record.ParseFromString(decoded->records[i])) {
      log.records.pop_back();
      log.tail_problem = absl::StrCat("record ", i, " at byte ", offset, ": not a SessionLogRecord");
      good_bytes = offset;
      break;
    }
    offset += journal::kFrameHeaderBytes + static_cast<int64_t>(decoded->records[i].size());
    std::string().swap(decoded->records[i]);  // parsed: its bytes go
  }
  if (log.records.empty() || !log.records[0].has_create() || log.records[0].create().session_id() != session_id) {
    return set_aside(log.records.empty() ? "no readable create record" : "its first record is not this session's create");
  }
  log.cut_bytes = decoded->file_bytes - good_bytes;
  absl::StatusOr<std::unique_ptr<journal::LogWriter>> writer = journal::LogWriter::OpenForAppend(path, good_bytes, policy_);
  if (!writer.ok()) return absl::Status(writer.status().code(), absl::StrCat(path, ": ", writer.status().message()));
  log.journal = Track(*std::move(writer));
  if (log.cut_bytes > 0 || !log.tail_problem.empty()) {
    absl::MutexLock lock(&mu_);
    ++stats_.tails_cut;
  }
  return log;
}

void FileSessionStore::SyncDue(absl::Time now) {
  if (policy_.mode != journal::FsyncMode::kInterval) return;
  std::vector<std::shared_ptr<Writer>> writers;
  {
    absl::MutexLock lock(&mu_);
    for (const std::weak_ptr<Writer>& w : writers_) {
      if (std::shared_ptr<Writer> writer = w.lock()) writers.push_back(std::move(writer));
    }
  }
  for (const std::shared_ptr<Writer>& writer : writers) {
    absl::Status status;
    {
      absl::MutexLock lock(&writer->mu);
      status = writer->log->SyncIfDue(now);
    }
    if (!status.ok()) CountAppend(status, 0);
  }
}

FileSessionStore::Stats FileSessionStore::stats() const {
  absl::MutexLock lock(&mu_);
  Stats stats = stats_;
  stats.open_journals = 0;
  for (const std::weak_ptr<Writer>& w : writers_) stats.open_journals += !w.expired();
  return stats;
}

bool FileSessionStore::failing() const {
  absl::MutexLock lock(&mu_);
  return failing_;
}

}  // namespace hotfire::server
