#include "hotfire/server/session_registry.h"

#include <algorithm>
#include <random>
#include <string>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/escaping.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/strip.h"
#include "hotfire/protocol/status_reason.h"
#include "hotfire/server/create_request_validation.h"
#include "hotfire/server/proto_time.h"
#include "hotfire/server/session_filter.h"

namespace hotfire::server {
namespace {

std::string TenantRunKey(const std::string& tenant, const std::string& run_id) {
  return absl::StrCat(tenant, std::string(1, '\0'), run_id);
}

// What a new session is told while the server drains (docs/operations.md, "Draining on SIGTERM").
absl::Status DrainingError() { return absl::UnavailableError("the server is draining; create the session elsewhere"); }

std::string NotFound(const std::string& session_id) { return absl::StrCat("session ", session_id, " not found"); }

uint32_t NonZeroRandom32() {
  std::random_device device;
  uint32_t bits = 0;
  while (bits == 0) bits = device();
  return bits;
}

// Page tokens: web-safe base64 of "p1:<creation number>", the creation number of the last
// session listed; the next page starts just before it. Opaque to clients; anything that does not
// decode to a number this registry has handed out is refused.
constexpr char kTokenPrefix[] = "p1:";

std::string EncodePageToken(uint64_t creation) {
  return absl::WebSafeBase64Escape(absl::StrCat(kTokenPrefix, creation));
}

// 64 random bits for a session id. The ids need only be unique (the registry checks) and not
// follow from one another; the tenant check, not the id, is the boundary between tenants.
uint64_t RandomBits() {
  thread_local std::mt19937_64 engine(std::random_device{}());
  return engine();
}

}  // namespace

std::optional<uint32_t> SessionRegistry::BootIdOf(std::string_view session_id) {
  // "s-" + 8 hex + "-" + 16 hex.
  if (session_id.size() != 2 + 8 + 1 + 16 || session_id.substr(0, 2) != "s-" || session_id[10] != '-') {
    return std::nullopt;
  }
  const auto hex = [](std::string_view digits) {
    for (char c : digits) {
      if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return false;
    }
    return true;
  };
  if (!hex(session_id.substr(2, 8)) || !hex(session_id.substr(11))) return std::nullopt;
  uint32_t boot = 0;
  if (!absl::SimpleHexAtoi(absl::string_view(session_id.data() + 2, 8), &boot)) return std::nullopt;
  return boot;
}

SessionRegistry::SessionRegistry(RegistryOptions options, SessionLimits limits)
    : options_(std::move(options)),
      limits_(limits),
      boot_id_(options_.boot_id != 0 ? options_.boot_id : NonZeroRandom32()),
      admission_(options_.max_sessions_total, options_.max_watchers_total) {}

absl::StatusOr<SessionRegistry::CreateResult> SessionRegistry::Create(const std::string& tenant,
                                                                       const TenantAllowance& allowance,
                                                                       const v1::CreateSessionRequest& request,
                                                                       absl::Time now) {
  // The request's shape, without the lock (cheap: no engine yet). The factory checks it again as
  // it builds; here it gives admission the run's detectors and declared rate.
  absl::StatusOr<RunConfig> valid = ValidateCreateRequest(request, limits_);
  if (!valid.ok()) return valid.status();
  const std::string key = TenantRunKey(tenant, request.run_id());

  // 1. Under the lock: the run is new, and admitted; a reservation holds its place.
  std::string id;
  Admission::Reservation reservation = 0;
  {
    absl::MutexLock lock(&mu_);
    for (;;) {
      const auto existing = by_tenant_run_.find(key);
      if (existing != by_tenant_run_.end()) {
        const std::shared_ptr<Session>& session = by_id_.at(existing->second);
        if (session->SameRequest(request)) return CreateResult{session, false};
        return absl::AlreadyExistsError(absl::StrCat("run_id '", request.run_id(), "' already has session ",
                                                     session->session_id(),
                                                     " with a different record or configuration"));
      }
      if (!building_.contains(key)) break;
      // A create of this run is being built (a client's retry, or two clients at once): its
      // outcome decides this one's, as if this one had come just after it.
      ++waiting_;
      build_settled_.Wait(&mu_);
      --waiting_;
    }
    if (draining_) return DrainingError();
    absl::StatusOr<Admission::Reservation> admitted = admission_.Reserve(
        {tenant, allowance, static_cast<int32_t>(valid->detectors.size()), valid->sample_rate_hz},
        OpenLoadLocked(tenant));
    if (!admitted.ok()) return admitted.status();
    reservation = *admitted;
    id = NewSessionIdLocked();
    building_[key] = id;
  }

  // 2. Without the lock: the engine (RunMonitor::Create: ~2 s for several tuned detectors under
  // the sanitizers) and the journal's first record (a disk write). Finds, lists and other
  // creates go on meanwhile.
  absl::StatusOr<std::shared_ptr<Session>> built = Build(id, tenant, allowance, request, now);

  // 3. Under the lock: inserted (it now counts as open), or its place given back.
  bool forget_journal = false;
  absl::StatusOr<CreateResult> result;
  {
    absl::MutexLock lock(&mu_);
    admission_.Release(reservation);
    building_.erase(key);
    build_settled_.SignalAll();
    if (!built.ok()) {
      result = built.status();
    } else if (draining_) {
      // Draining began while it was built: refused like any new session, before anyone heard of it.
      forget_journal = options_.store != nullptr;
      result = DrainingError();
    } else {
      AddLocked(*built);
      result = CreateResult{*std::move(built), true};
    }
  }
  if (forget_journal) {
    built->reset();  // closes the journal before its file goes
    options_.store->Forget(id);
  }
  return result;
}

absl::StatusOr<std::shared_ptr<Session>> SessionRegistry::Build(const std::string& id, const std::string& tenant,
                                                                const TenantAllowance& allowance,
                                                                const v1::CreateSessionRequest& request,
                                                                absl::Time now) const {
  SessionLimits limits = limits_;
  limits.max_detectors = std::min(limits.max_detectors, allowance.max_detectors_per_session);
  absl::StatusOr<std::unique_ptr<Session>> created =
      options_.session_factory ? options_.session_factory(id, tenant, request, limits, now)
                               : Session::Create(id, tenant, request, limits, now);
  if (!created.ok()) return created.status();
  std::shared_ptr<Session> session = *std::move(created);
  if (options_.store != nullptr) {
    // Stored before anyone hears of the session: a created run is a recoverable run.
    v1::SessionLogRecord record;
    *record.mutable_time() = TimestampFromTime(now);
    record.mutable_create()->set_session_id(id);
    record.mutable_create()->set_tenant(tenant);
    *record.mutable_create()->mutable_request() = request;
    absl::StatusOr<std::unique_ptr<SessionJournal>> journal = options_.store->Open(id, record);
    if (!journal.ok()) {
      return absl::Status(journal.status().code(),
                          absl::StrCat("the session could not be stored (--data_dir): ", journal.status().message()));
    }
    session->SetJournal(*std::move(journal));
  }
  return session;
}

Admission::OpenLoad SessionRegistry::OpenLoadLocked(const std::string& tenant) const {
  Admission::OpenLoad load;
  for (const std::shared_ptr<Session>& session : order_) {
    if (!session->open()) continue;
    ++load.total;
    if (session->tenant() != tenant) continue;
    ++load.tenant;
    load.tenant_samples_per_second += session->sample_rate_hz();
  }
  return load;
}

std::string SessionRegistry::NewSessionIdLocked() const {
  // Unique (also among the ids reserved by builds), and not derivable from another tenant's ids
  // (the tenant check is the boundary).
  std::string id;
  bool taken = true;
  while (taken) {
    id = absl::StrFormat("s-%08x-%016x", boot_id_, RandomBits());
    taken = by_id_.contains(id);
    for (const auto& [key, building] : building_) taken = taken || building == id;
  }
  return id;
}

void SessionRegistry::AddLocked(std::shared_ptr<Session> session) {
  session->SetInstance(options_.instance_name);
  if (options_.observers != nullptr) {
    session->SetObserver(options_.observers->ForSession(session->tenant(), session->detector_kinds()));
  }
  const std::string id = session->session_id();
  by_tenant_run_[TenantRunKey(session->tenant(), session->run_id())] = id;
  creation_[id] = next_id_++;
  order_.push_back(session);
  by_id_[id] = std::move(session);
}

absl::Status SessionRegistry::Adopt(std::shared_ptr<Session> session) {
  absl::MutexLock lock(&mu_);
  if (by_id_.contains(session->session_id())) {
    return absl::AlreadyExistsError(absl::StrCat("session ", session->session_id(), " is already held"));
  }
  if (by_tenant_run_.contains(TenantRunKey(session->tenant(), session->run_id()))) {
    return absl::AlreadyExistsError(absl::StrCat("run_id '", session->run_id(), "' of tenant '", session->tenant(),
                                                 "' is already held by another session"));
  }
  AddLocked(std::move(session));
  return absl::OkStatus();
}

absl::StatusOr<std::shared_ptr<Session>> SessionRegistry::Find(const std::string& tenant,
                                                               const std::string& session_id) const {
  absl::MutexLock lock(&mu_);
  const auto it = by_id_.find(session_id);
  if (it != by_id_.end() && it->second->tenant() == tenant) return it->second;
  // Another tenant's session answers exactly like a missing one. An id of another instance's
  // (or of this one's earlier life) cannot be another tenant's session here: it is lost.
  const std::optional<uint32_t> boot = BootIdOf(session_id);
  if (it == by_id_.end() && boot.has_value() && *boot != boot_id_) {
    return protocol::SessionLostError(absl::StrFormat(
        "session %s is lost: it was issued by server instance boot %08x, and this is instance '%s' boot %08x "
        "(its instance died or restarted, or the call was routed elsewhere); start the run again as a new session",
        session_id, *boot, options_.instance_name, boot_id_));
  }
  return absl::NotFoundError(NotFound(session_id));
}

absl::StatusOr<int32_t> SessionRegistry::PageSize(int32_t requested) const {
  if (requested < 0) return absl::InvalidArgumentError(absl::StrCat("page_size: must be >= 0, got ", requested));
  if (requested == 0) return options_.default_page_size;
  // AIP-158: a page larger than the server serves is not an error; the server sends its maximum
  // and the client follows next_page_token as it would anyway.
  return std::min(requested, options_.max_page_size);
}

absl::StatusOr<v1::ListSessionsResponse> SessionRegistry::List(const std::string& tenant,
                                                               const v1::ListSessionsRequest& request) const {
  absl::StatusOr<int32_t> size = PageSize(request.page_size());
  if (!size.ok()) return size.status();
  const int32_t page_size = *size;
  absl::StatusOr<SessionFilter> filter = SessionFilter::FromRequest(request, limits_.max_string_length);
  if (!filter.ok()) return filter.status();
  std::vector<std::shared_ptr<Session>> page;
  bool more = false;
  uint64_t last_listed = 0;
  {
    absl::MutexLock lock(&mu_);
    uint64_t before = next_id_;  // list sessions created before this number
    if (!request.page_token().empty()) {
      std::string decoded;
      uint64_t creation = 0;
      if (!absl::WebSafeBase64Unescape(request.page_token(), &decoded) ||
          !absl::StartsWith(decoded, kTokenPrefix) ||
          !absl::SimpleAtoi(absl::StripPrefix(decoded, kTokenPrefix), &creation) || creation == 0 ||
          creation >= next_id_ || EncodePageToken(creation) != request.page_token()) {
        return absl::InvalidArgumentError("page_token: not a token from ListSessions");
      }
      before = creation;
    }
    // order_ is in creation order: walk it from the newest session created before `before`.
    for (auto it = order_.rbegin(); it != order_.rend(); ++it) {
      const std::shared_ptr<Session>& session = *it;
      const uint64_t creation = creation_.at(session->session_id());
      if (creation >= before) continue;
      if (session->tenant() != tenant) continue;
      const v1::SessionState state = session->state();
      if (!request.include_closed() && state != v1::SESSION_STATE_OPEN) continue;
      if (!filter->Matches(session->bench(), session->create_time(), state)) continue;
      if (static_cast<int32_t>(page.size()) == page_size) {
        more = true;
        break;
      }
      page.push_back(session);
      last_listed = creation;
    }
  }
  // Snapshots outside the registry's lock (each takes its session's).
  v1::ListSessionsResponse response;
  for (const std::shared_ptr<Session>& session : page) *response.add_sessions() = session->Snapshot();
  if (more) response.set_next_page_token(EncodePageToken(last_listed));
  return response;
}

absl::StatusOr<v1::RunSummary> SessionRegistry::Close(const std::string& tenant, const std::string& session_id,
                                                      const std::string& reason, absl::Time now) {
  absl::StatusOr<std::shared_ptr<Session>> session = Find(tenant, session_id);
  if (!session.ok()) return session.status();
  if (static_cast<int64_t>(reason.size()) > limits_.max_string_length) {
    return absl::InvalidArgumentError(absl::StrCat("reason: ", reason.size(), " characters exceeds the limit of ",
                                                   limits_.max_string_length, " (max_string_length)"));
  }
  return (*session)->Close(v1::SESSION_STATE_CLOSED, reason, now);
}

std::vector<std::shared_ptr<Session>> SessionRegistry::Sweep(absl::Time now) {
  std::vector<std::shared_ptr<Session>> expired;
  std::vector<absl::Duration> idle;
  {
    absl::MutexLock lock(&mu_);
    std::vector<std::shared_ptr<Session>> kept;
    kept.reserve(order_.size());
    for (std::shared_ptr<Session>& session : order_) {
      if (session->open()) {
        const absl::Duration for_how_long = now - session->last_activity();
        if (for_how_long > options_.idle_timeout) {
          expired.push_back(session);
          idle.push_back(for_how_long);
        }
        kept.push_back(std::move(session));
      } else if (now - session->close_time() > options_.closed_retention &&
                 (!options_.forget_only_archived || session->archived())) {
        // Forgotten: its run_id may be used again.
        by_tenant_run_.erase(TenantRunKey(session->tenant(), session->run_id()));
        creation_.erase(session->session_id());
        by_id_.erase(session->session_id());
        if (options_.store != nullptr) options_.store->Forget(session->session_id());
      } else {
        kept.push_back(std::move(session));
      }
    }
    order_ = std::move(kept);
  }
  // Closing notifies the streams and watchers: done without the registry's lock.
  for (size_t i = 0; i < expired.size(); ++i) {
    expired[i]->Close(v1::SESSION_STATE_EXPIRED, absl::StrCat("idle for ", absl::FormatDuration(idle[i])), now);
  }
  return expired;
}

void SessionRegistry::StartDraining(absl::Time deadline) {
  std::vector<std::shared_ptr<Session>> open;
  {
    absl::MutexLock lock(&mu_);
    if (draining_) return;  // told once
    draining_ = true;
    for (const std::shared_ptr<Session>& session : order_) {
      if (session->open()) open.push_back(session);
    }
  }
  for (const std::shared_ptr<Session>& session : open) session->NotifyDraining(deadline);
}

bool SessionRegistry::draining() const {
  absl::MutexLock lock(&mu_);
  return draining_;
}

std::vector<std::shared_ptr<Session>> SessionRegistry::AbandonAll(absl::Time now) {
  std::vector<std::shared_ptr<Session>> open;
  {
    absl::MutexLock lock(&mu_);
    for (const std::shared_ptr<Session>& session : order_) {
      if (session->open()) open.push_back(session);
    }
  }
  for (const std::shared_ptr<Session>& session : open) {
    session->Close(v1::SESSION_STATE_ABANDONED, "the server shut down before the run was closed", now);
  }
  return open;
}

int32_t SessionRegistry::open_sessions() const {
  absl::MutexLock lock(&mu_);
  int32_t count = 0;
  for (const std::shared_ptr<Session>& session : order_) count += session->open();
  return count;
}

int32_t SessionRegistry::open_sessions(const std::string& tenant) const {
  absl::MutexLock lock(&mu_);
  int32_t count = 0;
  for (const std::shared_ptr<Session>& session : order_) count += session->tenant() == tenant && session->open();
  return count;
}

int32_t SessionRegistry::creates_building() const {
  absl::MutexLock lock(&mu_);
  return admission_.reservations();
}

int32_t SessionRegistry::creates_waiting() const {
  absl::MutexLock lock(&mu_);
  return waiting_;
}

absl::Status SessionRegistry::AdmitWatcher() {
  absl::MutexLock lock(&mu_);
  return admission_.AdmitWatcher();
}

void SessionRegistry::ReleaseWatcher() {
  absl::MutexLock lock(&mu_);
  admission_.ReleaseWatcher();
}

int32_t SessionRegistry::watchers() const {
  absl::MutexLock lock(&mu_);
  return admission_.watchers();
}

void SessionRegistry::ForEach(const std::function<void(const std::shared_ptr<Session>&)>& fn) const {
  std::vector<std::shared_ptr<Session>> all;
  {
    absl::MutexLock lock(&mu_);
    all = order_;
  }
  for (const std::shared_ptr<Session>& session : all) fn(session);
}

}  // namespace hotfire::server
