// SessionJournal: where a session writes each input it accepts (configuration, batches, arming,
// acknowledgements, close) before it acts on it, so that a session can be rebuilt after the
// server dies (hotfired --data_dir; docs/durability.md). SessionStore: where the registry gets a
// journal for each new session and drops it when the session is forgotten.
//
// The session calls Append with its own mutex held, in the order the inputs take effect; an
// input whose Append fails is refused (a batch in-band with REASON_NOT_DURABLE, a control with
// ok = false, AcknowledgeAlarm with the append's error) and has no effect: nothing the client is
// told was processed can be missing from the journal.
//
// Group commit (hotfired --fsync batch, docs/durability.md): Append writes the record and
// returns without waiting for the disk; the store's syncer thread makes many appends durable
// with one fdatasync and then calls the journal's synced callback. The session holds back what
// it would tell the bench stream about those records (outputs, acknowledgements, rejections,
// control results) until that callback says they are on disk, so the promise above holds while
// the stream's next batch is read and processed during the wait.
//
// Thread-safety: a SessionJournal is called by one session, under that session's lock; an
// implementation that is also touched from elsewhere (a periodic sync, the group-commit syncer)
// locks for itself, and calls the synced callback holding none of its own locks. A SessionStore
// is thread-safe.
#ifndef HOTFIRE_SERVER_SESSION_JOURNAL_H_
#define HOTFIRE_SERVER_SESSION_JOURNAL_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "hotfire/v1/session_log.pb.h"

namespace hotfire::server {

class SessionJournal {
 public:
  virtual ~SessionJournal() = default;
  // Stores one record. OK: it is as durable as the store's fsync policy promises (batch: on
  // disk). RESOURCE_EXHAUSTED: no space; other codes: I/O errors. On error nothing of the
  // record remains and a later Append may succeed.
  virtual absl::Status Append(const v1::SessionLogRecord& record) = 0;

  // Group commit. False (the default): Append is as durable as the policy says when it returns.
  virtual bool group_commit() const { return false; }
  // Records appended so far (the create included): the ticket of the last one.
  virtual uint64_t appended() const { return 0; }
  // Called from the syncer thread once records [0, through) are on disk, or with the error of
  // a failed fdatasync (then what was appended since the last OK sync may be lost: the caller
  // must not tell anyone about it). Set once, before the first Append that needs it.
  using SyncedCallback = std::function<void(uint64_t through, const absl::Status& status)>;
  virtual void SetSyncedCallback(SyncedCallback callback) { (void)callback; }
  // Asks the syncer for a sync soon (after an Append whose answer is held).
  virtual void RequestSync() {}
  // Waits here until every appended record is on disk (for the answers that cannot wait for the
  // syncer: an attach, AcknowledgeAlarm, close). Returns appended() on success.
  virtual absl::StatusOr<uint64_t> SyncNow() { return appended(); }
};

class SessionStore {
 public:
  virtual ~SessionStore() = default;
  // A journal for a new session, holding `create` (its first record) when this returns.
  virtual absl::StatusOr<std::unique_ptr<SessionJournal>> Open(const std::string& session_id,
                                                               const v1::SessionLogRecord& create) = 0;
  // The session is gone from the registry (its closed retention passed): its journal goes too.
  virtual void Forget(const std::string& session_id) = 0;
};

}  // namespace hotfire::server

#endif  // HOTFIRE_SERVER_SESSION_JOURNAL_H_
