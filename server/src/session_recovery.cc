#include "hotfire/server/session_recovery.h"

#include <chrono>
#include <memory>
#include <utility>

#include "absl/strings/str_cat.h"
#include "hotfire/server/session.h"

namespace hotfire::server {

RecoveryReport RecoverSessions(FileSessionStore& store, SessionRegistry& registry, const SessionLimits& limits,
                               absl::Time now) {
  const auto start = std::chrono::steady_clock::now();
  FileSessionStore::Recovery recovery = store.RecoverAll();
  RecoveryReport report;
  report.unreadable = std::move(recovery.unreadable);
  for (FileSessionStore::RecoveredLog& log : recovery.logs) {
    RecoveredSession& out = report.sessions.emplace_back();
    out.session_id = log.session_id;
    out.records = static_cast<int64_t>(log.records.size());
    out.cut_bytes = log.cut_bytes;
    out.tail_problem = log.tail_problem;
    const v1::SessionLogCreate& create = log.records.front().create();
    out.tenant = create.tenant();
    out.run_id = create.request().run_id();
    absl::StatusOr<std::unique_ptr<Session>> session = Session::Recover(log.records, limits, now);
    if (!session.ok()) {
      out.status = session.status();
      continue;
    }
    (*session)->SetJournal(std::move(log.journal));
    std::shared_ptr<Session> shared = *std::move(session);
    const v1::Session snapshot = shared->Snapshot();
    out.state = snapshot.state();
    out.samples_processed = snapshot.counts().samples_processed();
    out.status = registry.Adopt(std::move(shared));
  }
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

}  // namespace hotfire::server
