#include "hotfire/dashboard/session_merge.h"

#include <algorithm>
#include <set>
#include <tuple>

#include "absl/strings/str_cat.h"

namespace hotfire::dashboard {

MergedSessions MergeSessionLists(const std::vector<BackendListing>& listings, size_t max_sessions) {
  MergedSessions merged;
  std::vector<const BackendListing*> order;
  for (const BackendListing& l : listings) order.push_back(&l);
  std::stable_sort(order.begin(), order.end(),
                   [](const BackendListing* a, const BackendListing* b) { return a->backend < b->backend; });
  std::set<std::string> seen;
  for (const BackendListing* l : order) {
    if (!l->sessions.ok()) {
      merged.errors.push_back(ListingErrorText(l->address, l->sessions.status(), l->archived));
      continue;
    }
    if (l->truncated) merged.truncated = true;
    for (const v1::Session& s : *l->sessions) {
      if (!seen.insert(s.session_id()).second) continue;
      merged.sessions.push_back({l->backend, s});
    }
  }
  auto key = [](const MergedSession& m) {
    const auto& t = m.session.create_time();
    // Newest first: negate the time; then backend, session id ascending.
    return std::make_tuple(-t.seconds(), -static_cast<int64_t>(t.nanos()), m.backend, m.session.session_id());
  };
  std::sort(merged.sessions.begin(), merged.sessions.end(),
            [&key](const MergedSession& a, const MergedSession& b) { return key(a) < key(b); });
  if (merged.sessions.size() > max_sessions) {
    merged.sessions.resize(max_sessions);
    merged.truncated = true;
  }
  return merged;
}

std::string ListingErrorText(const std::string& address, const absl::Status& status, bool archived) {
  switch (status.code()) {
    case absl::StatusCode::kUnavailable:
    case absl::StatusCode::kDeadlineExceeded:
      return absl::StrCat(address, ": unreachable (", status.message(), ")");
    case absl::StatusCode::kFailedPrecondition:
      // hotfired's only FAILED_PRECONDITION for a listing: the archive was asked of a server
      // started without --data_dir. Saying so keeps it from reading as a broken instance; its
      // own message says the same at twice the length, too long for the page's narrow list.
      if (archived) return absl::StrCat(address, ": keeps no run archive (hotfired runs without --data_dir)");
      break;
    default:
      break;
  }
  return absl::StrCat(address, ": ", status.message());
}

}  // namespace hotfire::dashboard
