#include "hotfire/server/file_session_store.h"

#include <fcntl.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <system_error>
#include <utility>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "hotfire/journal/record_codec.h"
#include "hotfire/server/proto_time.h"
#include "hotfire/server/session_registry.h"

namespace hotfire::server {
namespace {

constexpr char kLogSuffix[] = ".log";

// A writer keeps the buffer of its last round for the next one up to this size, so that a
// stream's rounds reuse one allocation instead of each allocating (and, past malloc's mmap
// threshold, mapping, faulting in and unmapping) a fresh one. Larger ones are freed.
constexpr size_t kMaxSpareFrameBytes = size_t{1} << 20;

// Asks the kernel to start writing [offset, offset + bytes) of `fd` back to the device, without
// waiting (sync_file_range SYNC_FILE_RANGE_WRITE); nothing is promised about durability.
void StartWriteback(int fd, int64_t offset, int64_t bytes) {
  if (fd < 0 || bytes <= 0) return;
  (void)::sync_file_range(fd, offset, bytes, SYNC_FILE_RANGE_WRITE);
}

}  // namespace

struct FileSessionStore::Writer {
  absl::Mutex mu;
  std::unique_ptr<journal::LogWriter> log ABSL_GUARDED_BY(mu);
  uint64_t appended ABSL_GUARDED_BY(mu) = 0;  // records in the log
  // The journal's synced callback; reset when the journal goes (a copy may still be running).
  std::shared_ptr<SessionJournal::SyncedCallback> callback ABSL_GUARDED_BY(mu);
  bool queued = false;  // in the store's sync_queue_ (guarded by the store's sync_mu_)
  // Group commit: the frames written since the syncer last took them, and where they start in
  // the file; the next round hands them to the commit log.
  std::string unsynced ABSL_GUARDED_BY(mu);
  int64_t unsynced_offset ABSL_GUARDED_BY(mu) = 0;
  std::string spare ABSL_GUARDED_BY(mu);  // empty; the capacity of an earlier round's frames
  std::string file_name;  // "<session id>.log", set before the writer is shared
};

// What a session holds: appends serialised records; the store syncs it (the interval policy's
// periodic sync, or the batch policy's group commit).
class FileSessionStore::FileJournal final : public SessionJournal {
 public:
  FileJournal(FileSessionStore* store, std::shared_ptr<Writer> writer)
      : store_(store), writer_(std::move(writer)) {}
  ~FileJournal() override {
    absl::MutexLock lock(&writer_->mu);
    writer_->callback.reset();
  }

  absl::Status Append(const v1::SessionLogRecord& record) override {
    const size_t payload_bytes = record.ByteSizeLong();
    absl::Status status;
    {
      absl::MutexLock lock(&writer_->mu);
      if (store_->group_commit_) {
        // The frame is encoded once, into what the next round hands to the commit log, and
        // written to the session log from there.
        std::string& unsynced = writer_->unsynced;
        const size_t start = unsynced.size();
        if (start == 0) writer_->unsynced_offset = writer_->log->bytes();
        if (payload_bytes > journal::kMaxRecordBytes) {
          status = writer_->log->Append(std::string(payload_bytes, '\0'));  // refused, with its message
        } else {
          unsynced.resize(start + journal::kFrameHeaderBytes + payload_bytes);
          record.SerializeWithCachedSizesToArray(
              reinterpret_cast<uint8_t*>(unsynced.data() + start + journal::kFrameHeaderBytes));
          journal::SealRecord(start, &unsynced);
          status = writer_->log->AppendFrame(std::string_view(unsynced).substr(start));
        }
        if (!status.ok()) unsynced.resize(start);
      } else {
        status = writer_->log->Append(record.SerializeAsString());
      }
      if (status.ok()) ++writer_->appended;
    }
    store_->CountAppend(status, static_cast<int64_t>(payload_bytes));
    // A full disk: the commit log's space is what a checkpoint can give back at once.
    if (status.code() == absl::StatusCode::kResourceExhausted && store_->group_commit_) store_->RequestCheckpoint();
    return status;
  }

  bool group_commit() const override { return store_->group_commit_; }
  uint64_t appended() const override {
    absl::MutexLock lock(&writer_->mu);
    return writer_->appended;
  }
  void SetSyncedCallback(SyncedCallback callback) override {
    absl::MutexLock lock(&writer_->mu);
    writer_->callback = std::make_shared<SyncedCallback>(std::move(callback));
  }
  void RequestSync() override {
    if (store_->group_commit_) store_->QueueSync(writer_);
  }
  absl::StatusOr<uint64_t> SyncNow() override {
    absl::Status status;
    uint64_t through = 0;
    {
      absl::MutexLock lock(&writer_->mu);
      status = writer_->log->Sync();
      through = writer_->appended;
    }
    if (!status.ok()) {
      store_->CountAppend(status, 0);
      return status;
    }
    return through;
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
  // What the last life committed but had not checkpointed goes back into its session logs
  // before anyone reads them (whatever the policy is now).
  const std::string commit_dir = data_dir + "/commit";
  absl::StatusOr<journal::CommitLog::RedoReport> redo = journal::CommitLog::Redo(commit_dir, sessions);
  if (!redo.ok()) {
    return absl::Status(redo.status().code(), absl::StrCat("--data_dir ", data_dir, ": ", redo.status().message()));
  }
  std::unique_ptr<journal::CommitLog> commit_log;
  if (policy.mode == journal::FsyncMode::kBatch) {
    absl::StatusOr<std::unique_ptr<journal::CommitLog>> created = journal::CommitLog::Create(commit_dir);
    if (!created.ok()) {
      return absl::Status(created.status().code(),
                          absl::StrCat("--data_dir ", data_dir, ": ", created.status().message()));
    }
    commit_log = *std::move(created);
  }
  auto store = std::unique_ptr<FileSessionStore>(
      new FileSessionStore(data_dir, policy, *std::move(lock), std::move(commit_log)));
  store->redo_ = *redo;
  return store;
}

FileSessionStore::FileSessionStore(std::string data_dir, journal::FsyncPolicy policy, journal::DataDirLock lock,
                                   std::unique_ptr<journal::CommitLog> commit_log)
    : data_dir_(std::move(data_dir)),
      sessions_dir_(data_dir_ + "/sessions"),
      policy_(policy),
      lock_(std::move(lock)),
      group_commit_(policy.mode == journal::FsyncMode::kBatch),
      commit_log_(std::move(commit_log)) {
  if (group_commit_) syncer_ = std::thread([this] { SyncLoop(); });
}

FileSessionStore::~FileSessionStore() {
  if (!syncer_.joinable()) return;
  {
    absl::MutexLock lock(&sync_mu_);
    stop_syncer_ = true;
  }
  syncer_.join();
}

void FileSessionStore::RequestCheckpoint() {
  absl::MutexLock lock(&sync_mu_);
  checkpoint_requested_ = true;
}

void FileSessionStore::QueueSync(const std::shared_ptr<Writer>& writer) {
  absl::MutexLock lock(&sync_mu_);
  if (writer->queued) return;
  writer->queued = true;
  sync_queue_.push_back(writer);
}

// One round makes every record appended to the queued logs until then durable with one
// fdatasync: the frames each log got since the last round go, as one write, to the commit log
// (journal/commit_log.h), which is synced once for all of them. While it runs, the sessions go
// on appending, and the next round covers all of that at once. If the commit log cannot take
// them (a full disk), the round syncs each session log instead, as the first design did.
// (One syncfs(2) for many logs was tried: it also writes back everything else dirty on the file
// system. Many fdatasyncs at once on several threads were no faster than one after the other.)
void FileSessionStore::SyncLoop() {
  struct Pending {
    std::shared_ptr<Writer> writer;
    journal::LogWriter::SyncTicket ticket;
    uint64_t through = 0;
    std::shared_ptr<SessionJournal::SyncedCallback> callback;
    std::string frames;  // the log's new frames, at `offset`
    int64_t offset = 0;
    absl::Status synced;
  };
  std::vector<journal::CommitLog::Entry> entries;
  for (;;) {
    std::vector<Pending> round;
    bool checkpoint_asked = false;
    {
      absl::MutexLock lock(&sync_mu_);
      sync_mu_.Await(absl::Condition(
          +[](FileSessionStore* self) ABSL_NO_THREAD_SAFETY_ANALYSIS {
            return self->stop_syncer_ || !self->sync_queue_.empty() || self->checkpoint_requested_;
          },
          this));
      checkpoint_asked = checkpoint_requested_;
      checkpoint_requested_ = false;
      if (sync_queue_.empty() && stop_syncer_) return;
      for (std::shared_ptr<Writer>& w : sync_queue_) {
        w->queued = false;
        Pending& p = round.emplace_back();
        p.writer = std::move(w);
      }
      sync_queue_.clear();
    }
    for (Pending& p : round) {
      absl::MutexLock lock(&p.writer->mu);
      p.ticket = p.writer->log->BeginSync();
      p.through = p.writer->appended;
      p.callback = p.writer->callback;
      p.frames.swap(p.writer->unsynced);
      p.writer->unsynced.swap(p.writer->spare);  // appends go on into the last round's buffer
      p.offset = p.writer->unsynced_offset;
    }
    if (round.empty()) {  // only asked for a checkpoint
      Checkpoint();
      continue;
    }
    // The writes and the wait, with no lock held: the sessions append meanwhile.
    entries.clear();
    int64_t round_bytes = 0;
    for (const Pending& p : round) {
      entries.push_back({p.writer->file_name, p.offset, p.frames});
      round_bytes += static_cast<int64_t>(p.frames.size());
    }
    const absl::Time commit_start = absl::Now();
    const absl::Status committed = commit_log_->Commit(entries);
    const double commit_seconds = absl::ToDoubleSeconds(absl::Now() - commit_start);
    for (Pending& p : round) {
      if (!committed.ok()) p.synced = journal::LogWriter::WaitForDisk(p.ticket);
      if (committed.ok() && !p.frames.empty()) {
        touched_.push_back(p.writer);
        // The session log's copy of these frames is durable through the commit log; start its
        // own writeback now, so that the checkpoint's fdatasync of each log (every
        // kCheckpointBytes) finds little left to write instead of stalling every stream for the
        // whole 64 MiB at once. Only a hint: it waits for nothing, and its errors are the
        // checkpoint's to see.
        StartWriteback(p.ticket.fd, p.offset, static_cast<int64_t>(p.frames.size()));
      }
    }
    if (touched_.size() > 4096) {  // the same writers round after round
      std::sort(touched_.begin(), touched_.end());
      touched_.erase(std::unique(touched_.begin(), touched_.end()), touched_.end());
    }
    if (committed.ok()) {  // counted before anyone is told (a caller may read stats then)
      absl::MutexLock lock(&mu_);
      ++stats_.commits;
      stats_.commit_bytes += round_bytes;
      stats_.commit_seconds += commit_seconds;
    }
    for (Pending& p : round) {
      if (!committed.ok()) {
        absl::MutexLock lock(&p.writer->mu);
        p.writer->log->EndSync(p.ticket, p.synced);
      }
      if (p.synced.ok()) {
        absl::MutexLock lock(&mu_);
        ++stats_.group_syncs;
      } else {
        CountAppend(p.synced, 0);
      }
      if (p.callback != nullptr) (*p.callback)(p.through, p.synced);  // holding none of the store's locks
      if (p.frames.capacity() <= kMaxSpareFrameBytes) {
        p.frames.clear();
        absl::MutexLock lock(&p.writer->mu);
        if (p.writer->spare.capacity() < p.frames.capacity()) p.writer->spare.swap(p.frames);
      }
    }
    // A full disk: the checkpoint gives the commit log's space back to the session logs.
    if (commit_log_->bytes() >= kCheckpointBytes || !committed.ok() || checkpoint_asked) Checkpoint();
  }
}

// Between rounds, on the syncer thread (so no commit runs meanwhile): every session log written
// into the commit log since the last checkpoint is synced itself, then the commit log is emptied.
// A failed sync keeps it as it is (Redo at the next start writes it back again: nothing is lost,
// it only stays longer). The rounds wait meanwhile: one fdatasync per log written since.
void FileSessionStore::Checkpoint() {
  const absl::Time start = absl::Now();
  CheckpointLogs();
  absl::MutexLock lock(&mu_);
  stats_.checkpoint_seconds += absl::ToDoubleSeconds(absl::Now() - start);
}

void FileSessionStore::CheckpointLogs() {
  std::vector<std::shared_ptr<Writer>> writers;
  writers.swap(touched_);
  std::sort(writers.begin(), writers.end());
  writers.erase(std::unique(writers.begin(), writers.end()), writers.end());
  bool all_synced = true;
  for (const std::shared_ptr<Writer>& writer : writers) {
    journal::LogWriter::SyncTicket ticket;
    {
      absl::MutexLock lock(&writer->mu);
      ticket = writer->log->BeginSync();
    }
    const absl::Status synced = journal::LogWriter::WaitForDisk(ticket);
    {
      absl::MutexLock lock(&writer->mu);
      writer->log->EndSync(ticket, synced);
    }
    all_synced = all_synced && synced.ok();
  }
  if (!all_synced) {
    // The commit log stays as it is, and so do these writers: the next checkpoint syncs them again.
    touched_.insert(touched_.end(), writers.begin(), writers.end());
    return;
  }
  if (absl::Status reset = commit_log_->Reset(); !reset.ok()) CountAppend(reset, 0);
  absl::MutexLock lock(&mu_);
  ++stats_.checkpoints;
}

std::string FileSessionStore::LogPath(const std::string& session_id) const {
  return absl::StrCat(sessions_dir_, "/", session_id, kLogSuffix);
}

journal::FsyncPolicy FileSessionStore::WriterPolicy() const {
  // Group commit: the syncer thread syncs, not the append.
  return group_commit_ ? journal::FsyncPolicy{journal::FsyncMode::kNone} : policy_;
}

std::unique_ptr<SessionJournal> FileSessionStore::Track(std::unique_ptr<journal::LogWriter> log, uint64_t records) {
  auto writer = std::make_shared<Writer>();
  writer->file_name = std::filesystem::path(log->path()).filename().string();
  {
    absl::MutexLock lock(&writer->mu);
    writer->log = std::move(log);
    writer->appended = records;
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
  absl::StatusOr<std::unique_ptr<journal::LogWriter>> log = journal::LogWriter::Create(LogPath(session_id), WriterPolicy());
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
  return Track(*std::move(log), /*records=*/1);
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
  absl::StatusOr<std::unique_ptr<journal::LogWriter>> writer = journal::LogWriter::OpenForAppend(path, good_bytes, WriterPolicy());
  if (!writer.ok()) return absl::Status(writer.status().code(), absl::StrCat(path, ": ", writer.status().message()));
  log.journal = Track(*std::move(writer), log.records.size());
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
