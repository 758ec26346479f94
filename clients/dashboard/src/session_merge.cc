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
      merged.errors.push_back(absl::StrCat(l->address, ": ", l->sessions.status().message()));
      continue;
    }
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

}  // namespace hotfire::dashboard
