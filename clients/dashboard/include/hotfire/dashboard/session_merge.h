// Merging the session lists of several hotfired instances (--hotfired=a,b,...) into the one list
// the page shows, so that a dashboard in front of a session-routing deployment shows every
// session. Sessions are newest first (create_time, then backend and session id, so the order is
// total and stable); a session id reported by two backends (two addresses of one server) is
// listed once, from the first backend in --hotfired order. A backend that failed is reported
// with its error rather than hiding the others, worded by what went wrong (ListingErrorText):
// the page shows these lines as they are. Pure; thread-safe.
#ifndef HOTFIRE_DASHBOARD_SESSION_MERGE_H_
#define HOTFIRE_DASHBOARD_SESSION_MERGE_H_

#include <cstddef>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::dashboard {

struct BackendListing {
  int backend = 0;         // index in --hotfired
  std::string address;     // for the page's error line
  absl::StatusOr<std::vector<v1::Session>> sessions;
  bool archived = false;   // the run archive was listed (ListSessionsRequest.archived)
  bool truncated = false;  // this backend had more sessions than were asked for
};

struct MergedSession {
  int backend = 0;
  v1::Session session;
};

struct MergedSessions {
  std::vector<MergedSession> sessions;  // at most max_sessions
  bool truncated = false;               // more than max_sessions were listed, or a backend had more
  std::vector<std::string> errors;      // ListingErrorText per failed backend
};

MergedSessions MergeSessionLists(const std::vector<BackendListing>& listings, size_t max_sessions);

// The page's line for a backend whose listing failed, "<address>: <what>": "unreachable
// (<hotfired's message>)" only when it could not be reached (UNAVAILABLE, DEADLINE_EXCEEDED);
// "keeps no run archive (...)" when the archive was asked of a hotfired without one
// (FAILED_PRECONDITION); otherwise hotfired's message as it is (a refused token, a bad filter).
std::string ListingErrorText(const std::string& address, const absl::Status& status, bool archived);

}  // namespace hotfire::dashboard

#endif  // HOTFIRE_DASHBOARD_SESSION_MERGE_H_
