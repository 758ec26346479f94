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
// Thread-safety: a SessionJournal is called by one session, under that session's lock; an
// implementation that is also touched from elsewhere (a periodic sync) locks for itself. A
// SessionStore is thread-safe.
#ifndef HOTFIRE_SERVER_SESSION_JOURNAL_H_
#define HOTFIRE_SERVER_SESSION_JOURNAL_H_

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
