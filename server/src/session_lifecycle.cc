#include "hotfire/server/session_lifecycle.h"

#include <algorithm>
#include <memory>
#include <utility>

#include "absl/container/flat_hash_map.h"
#include "hotfire/server/session.h"

namespace hotfire::server {

SessionLifecycle::SessionLifecycle(SessionRegistry* registry, archive::RunArchive* archive, Clock* clock,
                                   LifecycleOptions options, LifecycleEvents events)
    : registry_(registry),
      clock_(clock),
      options_(std::move(options)),
      events_(std::move(events)),
      housekeeper_(registry, archive, HousekeeperOptions{options_.build_version}) {}

SessionLifecycle::~SessionLifecycle() { StopSweeping(); }

void SessionLifecycle::SetReadinessLocked() {
  const bool ready = !draining_ && !data_dir_failing_;
  if (ready == ready_) return;
  ready_ = ready;
  if (events_.readiness) events_.readiness(ready);
}

bool SessionLifecycle::ready() const {
  absl::MutexLock lock(&mu_);
  return ready_;
}

Housekeeper::Pass SessionLifecycle::SweepOnce() {
  if (options_.data_dir_failing) {
    const bool failing = options_.data_dir_failing();
    absl::MutexLock lock(&mu_);
    if (failing != data_dir_failing_) {
      data_dir_failing_ = failing;
      if (events_.data_dir) events_.data_dir(failing);
      SetReadinessLocked();
    }
  }
  Housekeeper::Pass pass = housekeeper_.RunOnce(clock_->Now());
  absl::MutexLock lock(&mu_);
  if (events_.swept) events_.swept(pass);
  return pass;
}

void SessionLifecycle::RunSweeps(absl::Notification& stop) {
  while (!clock_->WaitUntil(clock_->Now() + options_.sweep_period, stop)) SweepOnce();
}

void SessionLifecycle::StartSweeping() {
  absl::MutexLock lock(&mu_);
  if (sweeper_.joinable() || stop_sweeping_.HasBeenNotified()) return;
  sweeper_ = std::thread([this] { RunSweeps(stop_sweeping_); });
}

void SessionLifecycle::StopSweeping() {
  {
    absl::MutexLock lock(&mu_);
    if (!stop_sweeping_.HasBeenNotified()) stop_sweeping_.Notify();
  }
  if (sweeper_.joinable() && sweeper_.get_id() != std::this_thread::get_id()) sweeper_.join();
}

void SessionLifecycle::Hurry() {
  absl::MutexLock lock(&mu_);
  if (!hurry_.HasBeenNotified()) hurry_.Notify();
}

DrainReport SessionLifecycle::Drain() {
  DrainReport report;
  report.deadline = clock_->Now() + options_.drain_timeout;
  {
    // Not ready first, so that health answers NOT_SERVING before any stream hears of the drain.
    absl::MutexLock lock(&mu_);
    draining_ = true;
    SetReadinessLocked();
    if (events_.drain_started) events_.drain_started(report.deadline);
  }
  registry_->StartDraining(report.deadline);  // the service may have done it: then a no-op

  for (;;) {
    if (registry_->open_sessions() == 0) {
      report.end = DrainReport::End::kAllClosed;
      break;
    }
    const absl::Time now = clock_->Now();
    if (now >= report.deadline) {
      report.end = DrainReport::End::kTimedOut;
      break;
    }
    if (clock_->WaitUntil(std::min(now + options_.drain_poll, report.deadline), hurry_)) {
      report.end = DrainReport::End::kHurried;
      break;
    }
  }
  report.ended_at = clock_->Now();

  // Whether a stream was still attached is read before AbandonAll closes the sessions (which
  // detaches their streams).
  absl::flat_hash_map<std::string, bool> attached;
  registry_->ForEach([&attached](const std::shared_ptr<Session>& session) {
    if (session->open()) attached[session->session_id()] = session->Activity().attached;
  });
  for (const std::shared_ptr<Session>& session : registry_->AbandonAll(report.ended_at)) {
    const v1::Session s = session->Snapshot();
    const auto was = attached.find(s.session_id());
    report.unfinished.push_back({s.tenant(), s.session_id(), s.run_id(), s.counts().samples_processed(),
                                 s.counts().alarms_raised(), was != attached.end() && was->second});
  }
  report.kept = options_.keep_open_sessions;
  return report;
}

}  // namespace hotfire::server
