#include "inbox.h"

#include <algorithm>
#include <cstring>
#include <string>

#include "absl/strings/str_cat.h"
#include "hotfire/detector_output.h"
#include "hotfire/formats/outputs_proto.h"

namespace hotfire::capi {
namespace {

void CopyName(const std::string& from, char (&to)[HOTFIRE_NAME_BYTES]) {
  const size_t n = std::min(from.size(), sizeof(to) - 1);
  std::memcpy(to, from.data(), n);
  std::memset(to + n, 0, sizeof(to) - n);
}

hotfire_output ToCOutput(const DetectorOutput& o) {
  hotfire_output c{};
  c.residual = o.residual;
  c.delta = o.delta;
  c.s1 = o.s1;
  c.s2 = o.s2;
  c.estimate = o.estimate;
  c.nis = o.nis;
  c.covariance = o.covariance;
  c.flags = formats::FlagBits(o);
  // The C enums have the core's numbers (hotfire_c.h pins them; hotfire_c.cc checks it).
  c.state = static_cast<int32_t>(o.state);
  c.input_fault = static_cast<int32_t>(o.input_fault);
  return c;
}

}  // namespace

hotfire_event ToCEvent(const v1::AlarmEvent& event) {
  hotfire_event c{};
  c.id = event.id();
  c.episode_event_id = event.episode_event_id();
  c.kind = static_cast<int32_t>(event.kind());
  c.detector = event.detector();
  c.direction = static_cast<int32_t>(event.direction());
  c.start_ns = event.start_ns();
  c.end_ns = event.end_ns();
  c.t_ns = event.decided_ns();
  CopyName(event.detector_name(), c.detector_name);
  CopyName(event.flag(), c.flag);
  return c;
}

void Inbox::OnOutputs(const v1::Outputs& outputs) {
  absl::StatusOr<std::vector<DetectorOutput>> rows = formats::OutputsFromProto(outputs, detectors_);
  absl::MutexLock lock(&mu_);
  if (!error_.ok()) return;
  if (!rows.ok()) {
    error_ = absl::InternalError(
        absl::StrCat("outputs from sequence ", outputs.first_sequence(), ": ", rows.status().message()));
    return;
  }
  for (int i = 0; i < outputs.t_ns_size(); ++i) {
    t_ns_.push_back(outputs.t_ns(i));
    sequence_.push_back(outputs.first_sequence() + i);
    for (int d = 0; d < detectors_; ++d) outputs_.push_back(ToCOutput((*rows)[static_cast<size_t>(i) * detectors_ + d]));
  }
  if (outputs.t_ns_size() > 0) received_through_ = outputs.first_sequence() + outputs.t_ns_size() - 1;
}

void Inbox::PushEventLocked(const v1::AlarmEvent& event) {
  if (event.id() <= last_event_id_) return;  // a close's summary repeats what the stream delivered
  last_event_id_ = event.id();
  ++events_received_;
  events_.push_back(ToCEvent(event));
  while (static_cast<int64_t>(events_.size()) > max_events_) {
    events_.pop_front();
    ++events_dropped_;
  }
}

void Inbox::OnEvent(const v1::AlarmEvent& event) {
  absl::MutexLock lock(&mu_);
  PushEventLocked(event);
}

void Inbox::OnAttached(const v1::Attached&) {
  absl::MutexLock lock(&mu_);
  ++attaches_;
}

void Inbox::AddEvents(const std::vector<v1::AlarmEvent>& events) {
  absl::MutexLock lock(&mu_);
  for (const v1::AlarmEvent& e : events) PushEventLocked(e);
}

absl::Status Inbox::ReadOutputs(int64_t* t_ns, hotfire_output* outputs, int64_t max_samples, absl::Duration timeout,
                                Read* read) {
  *read = Read();
  absl::MutexLock lock(&mu_);
  auto ready = [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return !t_ns_.empty() || !error_.ok(); };
  mu_.AwaitWithTimeout(absl::Condition(&ready), timeout);
  if (!error_.ok()) return error_;
  const int64_t n = std::min<int64_t>(max_samples, static_cast<int64_t>(t_ns_.size()));
  if (n == 0) return absl::OkStatus();
  read->first_sequence = sequence_.front();
  std::copy(t_ns_.begin(), t_ns_.begin() + n, t_ns);
  const int64_t cells = n * detectors_;
  std::copy(outputs_.begin(), outputs_.begin() + cells, outputs);
  t_ns_.erase(t_ns_.begin(), t_ns_.begin() + n);
  sequence_.erase(sequence_.begin(), sequence_.begin() + n);
  outputs_.erase(outputs_.begin(), outputs_.begin() + cells);
  read->count = n;
  return absl::OkStatus();
}

absl::Status Inbox::ReadEvents(hotfire_event* events, int64_t capacity, absl::Duration timeout, int64_t* count) {
  *count = 0;
  absl::MutexLock lock(&mu_);
  auto ready = [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return !events_.empty(); };
  mu_.AwaitWithTimeout(absl::Condition(&ready), timeout);
  const int64_t n = std::min<int64_t>(capacity, static_cast<int64_t>(events_.size()));
  std::copy(events_.begin(), events_.begin() + n, events);
  events_.erase(events_.begin(), events_.begin() + n);
  *count = n;
  return absl::OkStatus();
}

int64_t Inbox::unread_samples() const {
  absl::MutexLock lock(&mu_);
  return static_cast<int64_t>(t_ns_.size());
}
int64_t Inbox::received_through() const {
  absl::MutexLock lock(&mu_);
  return received_through_;
}
uint64_t Inbox::last_event_id() const {
  absl::MutexLock lock(&mu_);
  return last_event_id_;
}
int64_t Inbox::events_dropped() const {
  absl::MutexLock lock(&mu_);
  return events_dropped_;
}
int64_t Inbox::events_received() const {
  absl::MutexLock lock(&mu_);
  return events_received_;
}
int64_t Inbox::attaches() const {
  absl::MutexLock lock(&mu_);
  return attaches_;
}

}  // namespace hotfire::capi
