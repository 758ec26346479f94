// ReplyGate: with a group-commit journal (hotfired --fsync batch, session_journal.h), the bench
// stream's answers about journal records not yet on disk wait here, and go out in order once the
// syncer reports those records durable: nothing the client is told can be lost by a crash.
//
// Records are counted from the journal's start: Start(n) when the journal is handed over with n
// records on disk, RecordAppended for each record after. An answer made when a records had been
// appended waits until records [0, a) are on disk; an answer waits too while an earlier one does
// (order is kept). Bounded: Hold says when more than kMaxHeld answers wait, and the session then
// waits for the disk itself (SessionJournal::SyncNow).
//
// Value type; not thread-safe (the session's mutex guards it).
#ifndef HOTFIRE_SERVER_REPLY_GATE_H_
#define HOTFIRE_SERVER_REPLY_GATE_H_

#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>

#include "hotfire/v1/session_service.pb.h"

namespace hotfire::server {

class ReplyGate {
 public:
  static constexpr size_t kMaxHeld = 4096;

  // The journal holds `appended` records, all on disk; nothing waits.
  void Start(uint64_t appended);
  void RecordAppended() { ++appended_; }

  // Whether an answer made now must wait (records not yet on disk, or earlier answers waiting).
  bool MustHold() const { return appended_ > durable_ || !held_.empty(); }
  // Holds `response` until the records appended so far are on disk. True when more than
  // kMaxHeld answers wait.
  bool Hold(v1::StreamResponse response);
  // Records [0, through) are on disk: sends the answers that waited for them, in order.
  void Release(uint64_t through, const std::function<void(v1::StreamResponse)>& send);
  // Every record appended is on disk and nothing waits.
  bool AllDurable() const { return durable_ >= appended_ && held_.empty(); }
  // Forgets what waits (the stream it was for is gone, or the disk failed: it is never sent).
  void Clear() { held_.clear(); }

  size_t held() const { return held_.size(); }
  uint64_t appended() const { return appended_; }

 private:
  struct Held {
    uint64_t through;  // records appended when the answer was made
    v1::StreamResponse response;
  };
  std::deque<Held> held_;
  uint64_t appended_ = 0;  // records in the journal
  uint64_t durable_ = 0;   // of those, known to be on disk
};

}  // namespace hotfire::server

#endif  // HOTFIRE_SERVER_REPLY_GATE_H_
