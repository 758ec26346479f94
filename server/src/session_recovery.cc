#include "hotfire/server/session_recovery.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <memory>
#include <optional>
#include <system_error>
#include <thread>
#include <tuple>
#include <utility>

#include "absl/strings/str_cat.h"
#include "hotfire/server/session.h"

namespace hotfire::server {
namespace {

// One log's outcome, before adoption.
struct Rebuilt {
  RecoveredSession report;
  std::optional<std::string> unreadable;
  std::unique_ptr<Session> session;
  std::tuple<int64_t, int32_t> created;  // the create record's time: the adoption order
};

Rebuilt RebuildOne(FileSessionStore& store, const std::string& path, const SessionLimits& limits, absl::Time now) {
  Rebuilt out;
  absl::StatusOr<FileSessionStore::RecoveredLog> log = store.Read(path);
  if (!log.ok()) {
    out.unreadable = std::string(log.status().message());
    return out;
  }
  RecoveredSession& r = out.report;
  r.session_id = log->session_id;
  r.records = static_cast<int64_t>(log->records.size());
  r.cut_bytes = log->cut_bytes;
  r.tail_problem = log->tail_problem;
  const v1::SessionLogRecord& first = log->records.front();
  r.tenant = first.create().tenant();
  r.run_id = first.create().request().run_id();
  out.created = {first.time().seconds(), first.time().nanos()};
  absl::StatusOr<std::unique_ptr<Session>> session = Session::Recover(log->records, limits, now);
  if (!session.ok()) {
    r.status = session.status();
    return out;
  }
  (*session)->SetJournal(std::move(log->journal));
  const v1::Session snapshot = (*session)->Snapshot();
  r.state = snapshot.state();
  r.samples_processed = snapshot.counts().samples_processed();
  out.session = *std::move(session);
  return out;
}

}  // namespace

RecoveryReport RecoverSessions(FileSessionStore& store, SessionRegistry& registry, const SessionLimits& limits,
                               absl::Time now, int threads) {
  const auto start = std::chrono::steady_clock::now();
  const std::vector<std::string> paths = store.LogPaths();
  RecoveryReport report;
  for (const std::string& path : paths) {
    std::error_code ignored;
    const auto size = std::filesystem::file_size(path, ignored);
    if (!ignored) report.log_bytes += static_cast<int64_t>(size);
  }
  if (threads <= 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  threads = std::max(1, std::min<int>(threads, static_cast<int>(paths.size())));
  report.threads = threads;
  std::vector<Rebuilt> rebuilt(paths.size());
  std::atomic<size_t> next{0};
  const auto work = [&] {
    for (size_t i = next++; i < paths.size(); i = next++) rebuilt[i] = RebuildOne(store, paths[i], limits, now);
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();

  std::sort(rebuilt.begin(), rebuilt.end(), [](const Rebuilt& a, const Rebuilt& b) {
    return std::tie(a.created, a.report.session_id) < std::tie(b.created, b.report.session_id);
  });
  for (Rebuilt& one : rebuilt) {
    if (one.unreadable.has_value()) {
      report.unreadable.push_back(*std::move(one.unreadable));
      continue;
    }
    if (one.session != nullptr) one.report.status = registry.Adopt(std::move(one.session));
    report.sessions.push_back(std::move(one.report));
  }
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

}  // namespace hotfire::server
