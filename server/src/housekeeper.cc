#include "hotfire/server/housekeeper.h"

#include <utility>

namespace hotfire::server {

Housekeeper::Housekeeper(SessionRegistry* registry, archive::RunArchive* archive, HousekeeperOptions options)
    : registry_(registry), archive_(archive), options_(std::move(options)) {}

Housekeeper::Pass Housekeeper::RunOnce(absl::Time now) {
  Pass pass;
  pass.expired = registry_->Sweep(now);
  if (archive_ == nullptr) return pass;

  std::vector<std::shared_ptr<Session>> to_store;
  registry_->ForEach([&](const std::shared_ptr<Session>& session) {
    if (session->archived()) return;
    const v1::SessionState state = session->state();
    if (state == v1::SESSION_STATE_CLOSED || state == v1::SESSION_STATE_EXPIRED) to_store.push_back(session);
  });
  for (const std::shared_ptr<Session>& session : to_store) {
    const absl::Status stored = archive_->Store(session->Export(options_.build_version));
    if (stored.ok()) {
      session->MarkArchived();
      failing_.erase(session->session_id());
      pass.archived.push_back(session);
    } else if (failing_.insert(session->session_id()).second) {
      pass.archive_failures.emplace_back(session->session_id(), stored);
    }
  }

  if (now >= next_retention_) {
    next_retention_ = now + options_.retention_period;
    pass.retention_ran = true;
    pass.retention_deleted = archive_->EnforceRetention(now);
  }
  return pass;
}

}  // namespace hotfire::server
