#include "hotfire/server/watcher_set.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "decimator.h"
#include "hotfire/server/session.h"

namespace hotfire::server {

struct WatcherSet::Watcher {
  uint64_t id = 0;
  WatchSink* sink = nullptr;
  Decimator decimator;
  bool decimated_this_batch = false;
  bool dropped = false;
};

WatcherSet::WatcherSet(std::string session_id, const SessionLimits& limits, double sample_rate_hz, int detectors,
                       int channels)
    : session_id_(std::move(session_id)),
      decimate_after_(limits.watch_queue_decimate),
      drop_after_(limits.watch_queue_drop),
      max_watchers_(limits.max_watchers_per_session),
      max_points_per_second_(limits.max_watch_points_per_second),
      max_buckets_per_message_(limits.max_samples_per_output_message),
      sample_rate_hz_(sample_rate_hz),
      detectors_(detectors),
      channels_(channels) {}

WatcherSet::~WatcherSet() = default;

absl::StatusOr<uint64_t> WatcherSet::Add(const v1::WatchRequest& request, WatchSink* sink) {
  if (static_cast<int64_t>(watchers_.size()) >= max_watchers_) {
    return absl::ResourceExhaustedError(absl::StrCat("watchers: session ", session_id_, " has ",
                                                     watchers_.size(), " watchers, the limit is ", max_watchers_,
                                                     " (max_watchers_per_session)"));
  }
  const double rate = request.max_points_per_second();
  if (!std::isfinite(rate) || rate < 0 || rate > max_points_per_second_) {
    return absl::InvalidArgumentError(
        absl::StrFormat("max_points_per_second: must be in [0, %g], got %g", max_points_per_second_, rate));
  }
  const double history_s = request.history_s();
  if (!std::isfinite(history_s) || history_s < 0) {
    return absl::InvalidArgumentError(absl::StrFormat("history_s: must be finite and >= 0, got %g", history_s));
  }
  watchers_.push_back(std::make_unique<Watcher>(
      Watcher{next_id_++, sink,
              Decimator(BucketSamples(sample_rate_hz_, rate), detectors_, channels_, request.include_inputs(),
                        max_buckets_per_message_),
              false, false}));
  return watchers_.back()->id;
}

WatcherSet::Watcher* WatcherSet::Find(uint64_t id) {
  for (auto& w : watchers_) {
    if (w->id == id) return w.get();
  }
  return nullptr;
}

void WatcherSet::Remove(uint64_t id) {
  watchers_.erase(std::remove_if(watchers_.begin(), watchers_.end(), [id](const auto& w) { return w->id == id; }),
                  watchers_.end());
}

void WatcherSet::RemoveDropped() {
  watchers_.erase(std::remove_if(watchers_.begin(), watchers_.end(), [](const auto& w) { return w->dropped; }),
                  watchers_.end());
}

// A slow watcher is decimated (at most once per batch), then dropped, judged after each send.
void WatcherSet::SendTo(Watcher& w, v1::WatchResponse response) {
  if (w.dropped) return;
  w.sink->Send(std::move(response));
  const size_t queued = w.sink->Queued();
  if (queued > drop_after_) {
    v1::WatchResponse notice;
    notice.mutable_notice()->set_kind(v1::WatchNotice::KIND_DROPPED);
    notice.mutable_notice()->set_message(absl::StrCat("watcher fell behind: ", queued,
                                                      " messages queued (limit watch_queue_drop=", drop_after_, ")"));
    w.sink->Send(std::move(notice));
    w.sink->End(absl::ResourceExhaustedError(absl::StrCat("watcher fell behind: ", queued, " messages queued")));
    w.dropped = true;
  } else if (queued > decimate_after_ && !w.decimated_this_batch &&
             static_cast<double>(w.decimator.bucket_samples()) < sample_rate_hz_) {
    // Halved at most once per batch, down to about a point per second of sample time (coarser
    // says nothing to a person); a watcher still falling behind then is dropped.
    w.decimator.DoubleBucket();
    w.decimated_this_batch = true;
    const double rate = sample_rate_hz_ / static_cast<double>(w.decimator.bucket_samples());
    v1::WatchResponse notice;
    notice.mutable_notice()->set_kind(v1::WatchNotice::KIND_DECIMATED);
    notice.mutable_notice()->set_rate(rate);
    notice.mutable_notice()->set_message(absl::StrFormat(
        "watcher fell behind: %d messages queued; points per second lowered to %g (%d samples per point)", queued,
        rate, w.decimator.bucket_samples()));
    w.sink->Send(std::move(notice));
  }
}

void WatcherSet::SendDecimated(Watcher& w) {
  for (v1::DecimatedOutputs& outputs : w.decimator.Take()) {
    v1::WatchResponse response;
    *response.mutable_outputs() = std::move(outputs);
    SendTo(w, std::move(response));
  }
}

void WatcherSet::Send(uint64_t id, v1::WatchResponse response) {
  if (Watcher* w = Find(id)) SendTo(*w, std::move(response));
}

void WatcherSet::SendToAll(const v1::WatchResponse& response) {
  for (auto& w : watchers_) SendTo(*w, response);
}

void WatcherSet::BeginBatch() {
  for (auto& w : watchers_) w->decimated_this_batch = false;
}

void WatcherSet::AddSample(int64_t sequence, int64_t t_ns, std::span<const DetectorOutput> row,
                           std::span<const double> inputs) {
  for (auto& w : watchers_) w->decimator.Add(sequence, t_ns, row, inputs);
}

void WatcherSet::AddSampleTo(uint64_t id, int64_t sequence, int64_t t_ns, std::span<const DetectorOutput> row,
                             std::span<const double> inputs) {
  if (Watcher* w = Find(id)) w->decimator.Add(sequence, t_ns, row, inputs);
}

void WatcherSet::SendComplete(int64_t next_sequence, const v1::DetectorChanges* changes) {
  for (auto& w : watchers_) {
    w->decimator.CloseIfComplete(next_sequence);
    SendDecimated(*w);
    if (changes != nullptr && changes->changes_size() > 0) {
      v1::WatchResponse response;
      *response.mutable_changes() = *changes;
      SendTo(*w, std::move(response));
    }
  }
}

void WatcherSet::SendCompleteTo(uint64_t id, int64_t next_sequence) {
  Watcher* w = Find(id);
  if (w == nullptr) return;
  w->decimator.CloseIfComplete(next_sequence);
  SendDecimated(*w);
}

void WatcherSet::CloseAll(const v1::Session& snapshot, const std::string& message) {
  for (auto& w : watchers_) {
    // The open bucket is as complete as it will ever be.
    w->decimator.Flush();
    SendDecimated(*w);
    if (w->dropped) continue;
    v1::WatchResponse session;
    *session.mutable_session() = snapshot;
    w->sink->Send(std::move(session));
    v1::WatchResponse notice;
    notice.mutable_notice()->set_kind(v1::WatchNotice::KIND_SESSION_CLOSED);
    notice.mutable_notice()->set_message(message);
    w->sink->Send(std::move(notice));
    w->sink->End(absl::OkStatus());
  }
  watchers_.clear();
}

}  // namespace hotfire::server
