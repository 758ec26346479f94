#include "hotfire/dashboard/browser_sessions.h"

#include <openssl/rand.h>

#include <utility>

#include "absl/status/status.h"
#include "absl/strings/escaping.h"

namespace hotfire::dashboard {

absl::StatusOr<std::string> RandomSessionId() {
  unsigned char bytes[16];
  if (RAND_bytes(bytes, sizeof bytes) != 1) return absl::InternalError("RAND_bytes failed: no session id");
  return absl::BytesToHexString(absl::string_view(reinterpret_cast<const char*>(bytes), sizeof bytes));
}

BrowserSessions::BrowserSessions(size_t max_sessions, absl::Duration idle_timeout, absl::Duration max_lifetime)
    : max_sessions_(max_sessions < 1 ? 1 : max_sessions), idle_timeout_(idle_timeout), max_lifetime_(max_lifetime) {}

bool BrowserSessions::ExpiredLocked(const BrowserSession& s, absl::Time now) const {
  return now - s.last_used > idle_timeout_ || now - s.created > max_lifetime_;
}

absl::StatusOr<BrowserSession> BrowserSessions::Create(std::string token, std::string tenant, std::string role,
                                                       absl::Time now) {
  absl::StatusOr<std::string> id = RandomSessionId();
  if (!id.ok()) return id.status();
  BrowserSession session{*id, std::move(token), std::move(tenant), std::move(role), now, now};
  absl::MutexLock lock(&mu_);
  for (auto it = sessions_.begin(); it != sessions_.end();) {
    it = ExpiredLocked(it->second, now) ? sessions_.erase(it) : std::next(it);
  }
  while (sessions_.size() >= max_sessions_) {
    auto idlest = sessions_.begin();
    for (auto it = sessions_.begin(); it != sessions_.end(); ++it) {
      if (it->second.last_used < idlest->second.last_used) idlest = it;
    }
    sessions_.erase(idlest);
  }
  sessions_[session.id] = session;
  return session;
}

std::optional<BrowserSession> BrowserSessions::Find(std::string_view id, absl::Time now) {
  absl::MutexLock lock(&mu_);
  auto it = sessions_.find(id);
  if (it == sessions_.end()) return std::nullopt;
  if (ExpiredLocked(it->second, now)) {
    sessions_.erase(it);
    return std::nullopt;
  }
  it->second.last_used = now;
  return it->second;
}

bool BrowserSessions::Remove(std::string_view id) {
  absl::MutexLock lock(&mu_);
  auto it = sessions_.find(id);
  if (it == sessions_.end()) return false;
  sessions_.erase(it);
  return true;
}

bool BrowserSessions::Contains(std::string_view id) const {
  absl::MutexLock lock(&mu_);
  return sessions_.find(id) != sessions_.end();
}

size_t BrowserSessions::Sweep(absl::Time now) {
  absl::MutexLock lock(&mu_);
  size_t n = 0;
  for (auto it = sessions_.begin(); it != sessions_.end();) {
    if (ExpiredLocked(it->second, now)) {
      it = sessions_.erase(it);
      ++n;
    } else {
      ++it;
    }
  }
  return n;
}

size_t BrowserSessions::size() const {
  absl::MutexLock lock(&mu_);
  return sessions_.size();
}

}  // namespace hotfire::dashboard
