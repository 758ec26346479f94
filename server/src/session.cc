#include "hotfire/server/session.h"

#include <openssl/evp.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <deque>
#include <optional>
#include <span>
#include <string>
#include <tuple>
#include <utility>
#include <variant>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/string_view.h"
#include "change_tracker.h"
#include "decimator.h"
#include "google/protobuf/io/coded_stream.h"
#include "google/protobuf/io/zero_copy_stream_impl_lite.h"
#include "hotfire/formats/outputs_proto.h"
#include "hotfire/formats/run_config_proto.h"
#include "hotfire/config_windows.h"
#include "hotfire/detector_kind.h"
#include "hotfire/run_monitor.h"
#include "hotfire/server/proto_time.h"
#include "hotfire/units.h"
#include "replay_buffer.h"
#include "hotfire/server/session_journal.h"

namespace hotfire::server {
namespace {

// The export's effective configuration carries the configured and the live arming commands: by
// default they fit in what the engine accepts.
static_assert(SessionLimits{}.max_arming_commands + SessionLimits{}.max_controls_per_session <=
              RunMonitor::kMaxArmingCommands);

// The bytes protobuf writes with deterministic serialisation (map order fixed), so that equal
// messages give equal bytes and the hash of a configuration is stable.
std::string DeterministicBytes(const google::protobuf::MessageLite& message) {
  std::string bytes;
  {
    google::protobuf::io::StringOutputStream stream(&bytes);
    google::protobuf::io::CodedOutputStream coded(&stream);
    coded.SetSerializationDeterministic(true);
    message.SerializeToCodedStream(&coded);
  }
  return bytes;
}

std::string Sha256Hex(absl::string_view bytes) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  if (EVP_Digest(bytes.data(), bytes.size(), digest, &length, EVP_sha256(), nullptr) != 1) return "";
  std::string hex;
  hex.reserve(2 * length);
  for (unsigned int i = 0; i < length; ++i) absl::StrAppendFormat(&hex, "%02x", digest[i]);
  return hex;
}

bool RunIdChar(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '.' ||
         c == ':' || c == '-';
}

// Strings are bounded as a matter of form (INVALID_ARGUMENT); counts and windows, which cost
// memory, as quotas (RESOURCE_EXHAUSTED).
absl::Status CheckLength(absl::string_view value, int32_t limit, absl::string_view field, absl::string_view limit_name) {
  if (static_cast<int64_t>(value.size()) <= limit) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrCat(field, ": ", value.size(), " characters exceeds the limit of ", limit,
                                                 " (", limit_name, ")"));
}

absl::Status CheckCount(int64_t count, int64_t limit, absl::string_view field, absl::string_view limit_name) {
  if (count <= limit) return absl::OkStatus();
  return absl::ResourceExhaustedError(
      absl::StrCat(field, ": ", count, " exceeds the limit of ", limit, " (", limit_name, ")"));
}

absl::Status CheckWindow(int64_t samples, int64_t limit, absl::string_view field) {
  if (samples <= limit) return absl::OkStatus();
  return absl::ResourceExhaustedError(absl::StrCat(field, ": ", samples, " samples exceeds the limit of ", limit,
                                                   " (max_theta_samples)"));
}

// Every window of the core configuration (after seconds -> samples), against max_theta_samples.
absl::Status CheckWindows(const RunConfig& config, int64_t limit) {
  for (const ConfigWindow& window : ListWindows(config)) {
    if (absl::Status s = CheckWindow(window.samples, limit, window.field); !s.ok()) return s;
  }
  return absl::OkStatus();
}

// The engine converts every channel to SI on input, so a residual on a channel is in the SI unit
// of the channel's quantity; "other" channels are not converted and keep the unit as given.
std::string ChannelSiUnit(const RunConfig& config, const std::string& name) {
  for (const ChannelConfig& channel : config.channels) {
    if (channel.name != name) continue;
    absl::StatusOr<UnitConversion> unit = ParseUnit(channel.unit);
    if (!unit.ok()) return channel.unit;
    switch (unit->quantity) {
      case Quantity::kPressure: return "Pa";
      case Quantity::kMassFlow: return "kg/s";
      case Quantity::kVolumeFlow: return "m3/s";
      case Quantity::kTemperature: return "K";
      case Quantity::kOther: return channel.unit.empty() ? "1" : channel.unit;
    }
  }
  return "1";
}

// c of Eq. (5): q / (q^0.125 sqrt(P1 - P2)); d of Eq. (6): dP2/dt / (q^0.125 sqrt(P1 - P2)).
// (With a volume-flow channel c has other units; the string states the mass-flow case.)
constexpr char kRlsCUnit[] = "kg/(s Pa^0.5 (kg/s)^0.125)";
constexpr char kEkfDUnit[] = "Pa/(s Pa^0.5 (kg/s)^0.125)";

std::string ResidualUnit(const RunConfig& config, const DetectorConfig& detector) {
  if (const auto* signal = std::get_if<SignalResidualConfig>(&detector.kind)) {
    return ChannelSiUnit(config, signal->channel);
  }
  if (const auto* passthrough = std::get_if<PassthroughResidualConfig>(&detector.kind)) {
    return ChannelSiUnit(config, passthrough->channel);
  }
  if (const auto* redline = std::get_if<RedlineConfig>(&detector.kind)) {
    return ChannelSiUnit(config, redline->channel);
  }
  if (std::holds_alternative<RlsResidualConfig>(detector.kind)) return kRlsCUnit;
  if (const auto* model = std::get_if<MultivariateResidualConfig>(&detector.kind)) {
    // A regression residual is in its target's unit; a squared prediction error has none.
    return model->method == MultivariateMethod::kRegression ? ChannelSiUnit(config, model->target) : "1";
  }
  if (std::holds_alternative<GroupConfig>(detector.kind)) return "1";  // a count of members
  const auto& ekf = std::get<EkfResidualConfig>(detector.kind);
  switch (ekf.residual) {
    case EkfResidualKind::kPredictionMinusMeasurement: return "Pa";
    case EkfResidualKind::kNormalizedInnovation: return "1";
    case EkfResidualKind::kParameterDeviation: return kEkfDUnit;
  }
  return "1";
}

// What RunConfigFromProto does to ArmingCommand.t_s (run_config_proto.cc).
int64_t SecondsToNsLikeFormats(double seconds) { return static_cast<int64_t>(std::round(seconds * 1e9)); }

// Seconds that RunConfigFromProto converts to a time in [lo, hi] ns (lo <= target <= hi): starts
// from target / 1e9 and steps one ulp at a time towards the interval if rounding moved it out.
// Below 2^51 ns (26 days) the first guess is always exact; on an epoch clock the interval must
// hold a representable double (about 0.25 us wide in 2024), which a half sample period does.
double SecondsConvertingInto(int64_t target, int64_t lo, int64_t hi) {
  double seconds = static_cast<double>(target) / 1e9;
  for (int i = 0; i < 256; ++i) {
    const int64_t ns = SecondsToNsLikeFormats(seconds);
    if (ns < lo) {
      seconds = std::nextafter(seconds, HUGE_VAL);
    } else if (ns > hi) {
      seconds = std::nextafter(seconds, -HUGE_VAL);
    } else {
      break;
    }
  }
  return seconds;
}

v1::AlarmEvent::Direction DirectionToProto(FlagDirection direction) {
  return direction == FlagDirection::kS1 ? v1::AlarmEvent::DIRECTION_S1 : v1::AlarmEvent::DIRECTION_S2;
}

}  // namespace

struct Session::State {
  struct Watcher {
    uint64_t id = 0;
    WatchSink* sink = nullptr;
    Decimator decimator;
    bool decimated_this_batch = false;
    bool dropped = false;
  };

  // An arming command from the stream, for the export's effective configuration.
  struct LiveArm {
    std::string detector;  // empty: every detector
    bool armed = true;
    bool resolved = false;  // the first valid sample after it was processed
    double t_s = 0;         // resolved: the ArmingCommand time that reproduces it
  };

  State(std::string id, SessionLimits session_limits, v1::CreateSessionRequest create_request, RunConfig core,
        RunMonitor run_monitor, absl::Time now)
      : session_id(std::move(id)),
        limits(session_limits),
        request(std::move(create_request)),
        config(std::move(core)),
        channels(static_cast<int>(config.channels.size())),
        detectors(run_monitor.detector_count()),
        monitor(std::move(run_monitor)),
        ring(limits.replay_buffer_samples, channels, detectors),
        tracker(detectors),
        create_time(now),
        last_activity(now),
        open_raised(detectors, {0, 0}) {
    config_sha256 = Sha256Hex(DeterministicBytes(request.config()));
    for (int c = 0; c < channels; ++c) channel_index[config.channels[c].name] = c;
    for (int d = 0; d < detectors; ++d) {
      v1::DetectorInfo& info = detector_infos.emplace_back();
      info.set_name(monitor->detector(d).name());
      info.set_kind(std::string(DetectorKindName(config.detectors[d])));
      info.set_s1_flag(monitor->detector(d).flag_names().s1);
      info.set_s2_flag(monitor->detector(d).flag_names().s2);
      info.set_residual_unit(ResidualUnit(config, config.detectors[d]));
      info.set_evidence(std::string(FlagEvidenceName(EvidenceOf(config, d))));
      info.set_s1_meaning(config.detectors[d].s1_meaning);
      if (UsesCusum(KindOf(config.detectors[d]))) info.set_threshold_factor(monitor->config().detectors[d].cusum.lambda);
      info.set_s2_meaning(config.detectors[d].s2_meaning);
    }
    column_of_channel.resize(channels);
    columns.resize(channels);
    row_inputs.resize(channels);
  }

  // ------------------------------------------------------------------------------------------
  // Messages

  std::string ClosedMessage() const { return absl::StrCat("session ", session_id, " is closed"); }

  v1::Session Snapshot() const {
    v1::Session s;
    s.set_session_id(session_id);
    s.set_run_id(request.run_id());
    s.set_tenant(tenant);
    s.set_state(state);
    *s.mutable_record() = request.record();
    *s.mutable_config() = request.config();
    s.set_config_sha256(config_sha256);
    *s.mutable_create_time() = TimestampFromTime(create_time);
    if (state != v1::SESSION_STATE_OPEN) *s.mutable_close_time() = TimestampFromTime(close_time);
    for (const v1::DetectorInfo& info : detector_infos) *s.add_detectors() = info;
    s.set_next_sequence(next_sequence);
    s.set_attached(sink != nullptr);
    *s.mutable_counts() = counts;
    s.set_open_alarms(static_cast<int32_t>(counts.alarms_raised() - alarms_cleared));
    s.set_watchers(static_cast<int32_t>(watchers.size()));
    if (any_processed) *s.mutable_last_sample_time() = TimestampFromTime(last_sample_time);
    s.set_instance(instance);
    return s;
  }

  v1::RunSummary Summary() const {
    v1::RunSummary summary;
    *summary.mutable_session() = Snapshot();
    for (const v1::AlarmEvent& event : events) *summary.add_alarms() = event;
    summary.set_first_t_ns(first_t_ns);
    summary.set_last_t_ns(last_t_ns);
    summary.set_close_reason(close_reason);
    return summary;
  }

  void SendToStream(v1::StreamResponse response) {
    if (sink == nullptr) return;
    if (GroupCommit() && (appended_records > durable_through || !held.empty())) {
      held.push_back(Held{appended_records, std::move(response)});
      if (held.size() > kMaxHeld) (void)SyncAndRelease();
      return;
    }
    sink->Send(std::move(response));
  }

  bool GroupCommit() const { return journal != nullptr && !replaying && journal->group_commit(); }

  // The syncer's report (or SyncNow's): records [0, through) are on disk, or the sync failed.
  void OnSynced(uint64_t through, const absl::Status& status) {
    if (!status.ok()) {
      if (journal_failure.ok()) {
        journal_failure = absl::Status(status.code(), absl::StrCat("the session log could not be synced (",
                                                                   status.message(), ")"));
      }
      // What is held may not be on disk: it is never told. The run resumes from what the disk
      // has once hotfired restarts (docs/durability.md).
      held.clear();
      if (sink != nullptr) {
        sink->End(absl::UnavailableError(absl::StrCat(
            "session ", session_id, ": ", journal_failure.message(),
            "; nothing after the last acknowledgement is kept: restart hotfired to recover the run from its log")));
        sink = nullptr;
      }
      return;
    }
    durable_through = std::max(durable_through, through);
    while (!held.empty() && held.front().through <= durable_through) {
      if (sink != nullptr) sink->Send(std::move(held.front().response));
      held.pop_front();
    }
  }

  // Waits here for every appended record to reach the disk, then sends what was held: for the
  // answers that cannot wait for the syncer (an attach, an out-of-band acknowledgement, close).
  absl::Status SyncAndRelease() {
    if (!GroupCommit()) return absl::OkStatus();
    if (!journal_failure.ok()) return journal_failure;
    if (durable_through >= appended_records && held.empty()) return absl::OkStatus();
    absl::StatusOr<uint64_t> through = journal->SyncNow();
    OnSynced(through.ok() ? *through : 0, through.status());
    return journal_failure;
  }

  void SendAck() {
    v1::StreamResponse response;
    response.mutable_ack()->set_processed_through(next_sequence - 1);
    response.mutable_ack()->set_samples_processed(counts.samples_processed());
    SendToStream(std::move(response));
  }

  // A slow watcher is decimated (at most once per batch), then dropped, judged after each send.
  void SendToWatcher(Watcher& w, v1::WatchResponse response) {
    if (w.dropped) return;
    w.sink->Send(std::move(response));
    const size_t queued = w.sink->Queued();
    if (queued > limits.watch_queue_drop) {
      v1::WatchResponse notice;
      notice.mutable_notice()->set_kind(v1::WatchNotice::KIND_DROPPED);
      notice.mutable_notice()->set_message(
          absl::StrCat("watcher fell behind: ", queued, " messages queued (limit watch_queue_drop=",
                       limits.watch_queue_drop, ")"));
      w.sink->Send(std::move(notice));
      w.sink->End(absl::ResourceExhaustedError(absl::StrCat("watcher fell behind: ", queued, " messages queued")));
      w.dropped = true;
    } else if (queued > limits.watch_queue_decimate && !w.decimated_this_batch &&
               static_cast<double>(w.decimator.bucket_samples()) < config.sample_rate_hz) {
      // Halved at most once per batch, down to about a point per second of sample time (coarser
      // says nothing to a person); a watcher still falling behind then is dropped.
      w.decimator.DoubleBucket();
      w.decimated_this_batch = true;
      const double rate = config.sample_rate_hz / static_cast<double>(w.decimator.bucket_samples());
      v1::WatchResponse notice;
      notice.mutable_notice()->set_kind(v1::WatchNotice::KIND_DECIMATED);
      notice.mutable_notice()->set_rate(rate);
      notice.mutable_notice()->set_message(absl::StrFormat(
          "watcher fell behind: %d messages queued; points per second lowered to %g (%d samples per point)",
          queued, rate, w.decimator.bucket_samples()));
      w.sink->Send(std::move(notice));
    }
  }

  void SendToWatchers(const v1::WatchResponse& response) {
    for (auto& w : watchers) SendToWatcher(*w, response);
  }

  void SendDecimated(Watcher& w) {
    for (v1::DecimatedOutputs& outputs : w.decimator.Take()) {
      v1::WatchResponse response;
      *response.mutable_outputs() = std::move(outputs);
      SendToWatcher(w, std::move(response));
    }
  }

  void RemoveDroppedWatchers() {
    watchers.erase(std::remove_if(watchers.begin(), watchers.end(), [](const auto& w) { return w->dropped; }),
                   watchers.end());
  }

  // ------------------------------------------------------------------------------------------
  // Events

  // Keeps `event` (the oldest is dropped past max_events_per_session: a resume that needs it
  // gets OUT_OF_RANGE, the summary lists the events still held).
  void StoreEvent(const v1::AlarmEvent& event) {
    if (limits.max_events_per_session <= 0) return;
    events.push_back(event);
    while (static_cast<int64_t>(events.size()) > limits.max_events_per_session) events.pop_front();
  }

  v1::AlarmEvent FromEngine(const AlarmEvent& e, int64_t decided_sequence, absl::Time now) {
    v1::AlarmEvent event;
    event.set_id(next_event_id++);
    event.set_detector(e.detector);
    event.set_detector_name(detector_infos[e.detector].name());
    event.set_direction(DirectionToProto(e.direction));
    event.set_flag(e.direction == FlagDirection::kS1 ? detector_infos[e.detector].s1_flag()
                                                     : detector_infos[e.detector].s2_flag());
    event.set_start_ns(e.start_ns);
    event.set_end_ns(e.end_ns);
    event.set_decided_ns(e.decided_ns);
    event.set_decided_sequence(decided_sequence);
    *event.mutable_time() = TimestampFromTime(now);
    uint64_t& raised = open_raised[e.detector][e.direction == FlagDirection::kS1 ? 0 : 1];
    if (e.kind == AlarmEvent::Kind::kRaised) {
      event.set_kind(v1::AlarmEvent::KIND_RAISED);
      raised = event.id();
      counts.set_alarms_raised(counts.alarms_raised() + 1);
    } else {
      event.set_kind(v1::AlarmEvent::KIND_CLEARED);
      event.set_episode_event_id(raised);
      raised = 0;
      ++alarms_cleared;
    }
    return event;
  }

  // The engine's events of this batch: ids, the sink, the watchers. `t` are the batch's new
  // sample times, the first with sequence `first_sequence`.
  void EmitEngineEvents(std::span<const int64_t> t, int64_t first_sequence, absl::Time now) {
    size_t cursor = 0;
    for (const AlarmEvent& e : engine_events) {
      // Events come in sample order; the deciding sample is the first (valid) one at decided_ns.
      while (cursor < t.size() && t[cursor] != e.decided_ns) ++cursor;
      const int64_t sequence = cursor < t.size() ? first_sequence + static_cast<int64_t>(cursor) : max_t_sequence;
      EmitEvent(FromEngine(e, sequence, now));
    }
  }

  void EmitEvent(const v1::AlarmEvent& event) {
    StoreEvent(event);
    v1::StreamResponse response;
    *response.mutable_event() = event;
    SendToStream(std::move(response));
    v1::WatchResponse watch;
    *watch.mutable_event() = event;
    SendToWatchers(watch);
  }

  // ------------------------------------------------------------------------------------------
  // Batches

  absl::Status CheckAttachment(uint64_t id) const {
    if (state != v1::SESSION_STATE_OPEN) return absl::FailedPreconditionError(ClosedMessage());
    if (sink == nullptr || id != attachment) {
      return absl::AbortedError(absl::StrCat("attachment ", id, " is no longer attached to session ", session_id,
                                             " (taken over or detached)"));
    }
    return absl::OkStatus();
  }

  void Reject(const v1::SampleBatch& batch, v1::BatchRejected::Reason reason, std::string message, bool consumed) {
    // Stream activity is counted in the life of the server that saw it, not again in a replay.
    if (!replaying) counts.set_batches_rejected(counts.batches_rejected() + 1);
    if (observer) observer->OnBatchRejected(reason, batch.t_ns_size());
    v1::StreamResponse response;
    v1::BatchRejected& rejected = *response.mutable_rejected();
    rejected.set_first_sequence(batch.first_sequence());
    rejected.set_samples(batch.t_ns_size());
    rejected.set_reason(reason);
    rejected.set_message(std::move(message));
    rejected.set_consumed(consumed);
    rejected.set_next_sequence(next_sequence);
    SendToStream(std::move(response));
  }

  // The structure of a batch: every channel exactly once, every column as long as t_ns. Fills
  // column_of_channel. Returns REASON_UNSPECIFIED when fine.
  v1::BatchRejected::Reason CheckStructure(const v1::SampleBatch& batch, std::string* message) {
    std::fill(column_of_channel.begin(), column_of_channel.end(), -1);
    const int n = batch.t_ns_size();
    for (int j = 0; j < batch.columns_size(); ++j) {
      const v1::Column& column = batch.columns(j);
      const auto it = channel_index.find(column.channel());
      if (it == channel_index.end()) {
        *message = absl::StrCat("columns[", j, "]: '", column.channel(), "' is not a channel of the run");
        return v1::BatchRejected::REASON_UNKNOWN_CHANNEL;
      }
      if (column_of_channel[it->second] >= 0) {
        *message = absl::StrCat("columns[", j, "]: channel '", column.channel(), "' already in columns[",
                                column_of_channel[it->second], "]");
        return v1::BatchRejected::REASON_DUPLICATE_CHANNEL;
      }
      if (column.values_size() != n) {
        *message = absl::StrCat("columns[", j, "] ('", column.channel(), "'): ", column.values_size(),
                                " values, t_ns has ", n);
        return v1::BatchRejected::REASON_RAGGED;
      }
      column_of_channel[it->second] = j;
    }
    for (int c = 0; c < channels; ++c) {
      if (column_of_channel[c] < 0) {
        *message = absl::StrCat("channel '", config.channels[c].name, "' (channels[", c, "]) has no column");
        return v1::BatchRejected::REASON_MISSING_CHANNEL;
      }
    }
    return v1::BatchRejected::REASON_UNSPECIFIED;
  }

  absl::Status ProcessBatch(uint64_t id, const v1::SampleBatch& batch, absl::Time now) {
    if (absl::Status s = CheckAttachment(id); !s.ok()) return s;
    AcceptBatch(batch, now);
    return absl::OkStatus();
  }

  // ------------------------------------------------------------------------------------------
  // Durability: every input that changes the session goes to the journal before it takes effect.

  // Stores one input (`fill` sets it on the record). OK without a journal and while replaying.
  template <typename Fill>
  absl::Status Journal(absl::Time now, Fill fill) {
    if (journal == nullptr || replaying) return absl::OkStatus();
    if (!journal_failure.ok()) return journal_failure;
    v1::SessionLogRecord record;
    *record.mutable_time() = TimestampFromTime(now);
    fill(record);
    absl::Status appended = journal->Append(record);
    if (appended.ok()) {
      ++appended_records;
      if (journal->group_commit()) journal->RequestSync();
    }
    return appended;
  }

  static std::string NotStored(absl::string_view what, const absl::Status& status) {
    return absl::StrCat(what, " not stored in the session log, so not applied (", status.message(),
                        "); send it again later");
  }

  // A batch from the stream or from the journal: checks, then steps or rejects it. Replies only
  // through the sink, so it never fails.
  void AcceptBatch(const v1::SampleBatch& batch, absl::Time now) {
    last_activity = now;
    const int64_t n = batch.t_ns_size();
    const int64_t first = batch.first_sequence();
    if (n == 0) {
      Reject(batch, v1::BatchRejected::REASON_EMPTY, "batch: no samples (t_ns is empty)", false);
      return;
    }
    if (n > limits.max_batch_samples) {
      Reject(batch, v1::BatchRejected::REASON_TOO_LARGE,
             absl::StrCat("batch: ", n, " samples exceeds the limit of ", limits.max_batch_samples,
                          " (max_batch_samples)"),
             false);
      return;
    }
    if (first < 0) {
      Reject(batch, v1::BatchRejected::REASON_SEQUENCE_GAP,
             absl::StrCat("first_sequence must be >= 0, got ", first, "; expected sequence ", next_sequence), false);
      return;
    }
    if (first > next_sequence) {
      Reject(batch, v1::BatchRejected::REASON_SEQUENCE_GAP,
             absl::StrCat("expected sequence ", next_sequence, ", got ", first), false);
      return;
    }
    if (first + n <= next_sequence) {  // all sent before: processed (or consumed) already
      counts.set_duplicate_samples(counts.duplicate_samples() + n);
      if (observer) ObserveDuplicates(n);
      SendAck();
      return;
    }
    // New samples: the batch changes the session (processed, or its sequence numbers consumed).
    if (absl::Status stored = Journal(now, [&](v1::SessionLogRecord& r) { *r.mutable_batch() = batch; });
        !stored.ok()) {
      Reject(batch, v1::BatchRejected::REASON_NOT_DURABLE, NotStored("batch", stored), false);
      return;
    }
    for (auto& w : watchers) w->decimated_this_batch = false;
    std::string message;
    if (const v1::BatchRejected::Reason reason = CheckStructure(batch, &message);
        reason != v1::BatchRejected::REASON_UNSPECIFIED) {
      // The new sequence numbers are consumed: the detectors never see these samples.
      const int64_t fresh = first + n - next_sequence;
      next_sequence = first + n;
      counts.set_samples_rejected(counts.samples_rejected() + fresh);
      Reject(batch, reason, std::move(message), true);
      for (auto& w : watchers) {
        w->decimator.CloseIfComplete(next_sequence);
        SendDecimated(*w);
      }
      RemoveDroppedWatchers();
      return;
    }
    Step(batch, first, n, now);
    RemoveDroppedWatchers();
  }

  // The new part of a well-formed batch: steps the detectors, keeps the buffers, sends.
  void Step(const v1::SampleBatch& batch, int64_t first, int64_t n, absl::Time now) {
    const int64_t skip = next_sequence - first;
    const int64_t m = n - skip;
    if (!replaying) counts.set_duplicate_samples(counts.duplicate_samples() + skip);
    const std::span<const int64_t> t(batch.t_ns().data() + skip, static_cast<size_t>(m));
    for (int c = 0; c < channels; ++c) {
      columns[c] = std::span<const double>(batch.columns(column_of_channel[c]).values().data() + skip,
                                           static_cast<size_t>(m));
    }
    outputs.clear();
    engine_events.clear();
    monitor->StepBatch(t, columns, &outputs, &engine_events);

    const int64_t first_new = next_sequence;
    const bool changes_to_stream = sink != nullptr && mode == v1::OUTPUT_MODE_CHANGES;
    const bool want_changes = changes_to_stream || !watchers.empty();
    v1::DetectorChanges changes;
    changes.set_first_sequence(first_new);
    changes.set_last_sequence(first + n - 1);
    int64_t invalid = 0;
    for (int64_t i = 0; i < m; ++i) {
      const int64_t sequence = first_new + i;
      const int64_t t_ns = t[i];
      // RunMonitor refuses a sample whose time does not increase; only the others move time on.
      if (!any_processed || t_ns > max_t_ns) {
        if (first_pending_arm < live_arms.size()) ResolveArms(t_ns);
        max_t_ns = t_ns;
        max_t_sequence = sequence;
        if (!any_processed) first_t_ns = t_ns;
        any_processed = true;
      }
      const std::span<const DetectorOutput> row(outputs.data() + i * detectors, static_cast<size_t>(detectors));
      for (const DetectorOutput& o : row) invalid += o.state == DetectorState::kInputInvalid;
      for (int c = 0; c < channels; ++c) row_inputs[c] = columns[c][i];
      ring.Append(sequence, t_ns, row_inputs, row);
      tracker.Step(sequence, t_ns, row, want_changes ? &changes : nullptr);
      for (auto& w : watchers) w->decimator.Add(sequence, t_ns, row, row_inputs);
    }
    last_t_ns = t[m - 1];
    next_sequence = first + n;
    counts.set_samples_processed(counts.samples_processed() + m);
    counts.set_batches_processed(counts.batches_processed() + 1);
    counts.set_invalid_input_samples(counts.invalid_input_samples() + invalid);
    last_sample_time = now;

    if (sink != nullptr) {
      if (changes_to_stream) {
        v1::StreamResponse response;
        *response.mutable_changes() = changes;
        SendToStream(std::move(response));
      } else {
        SendOutputs(first_new, t, outputs);
      }
    }
    // Watchers: complete buckets, then the exact changes; the events follow for everyone.
    for (auto& w : watchers) {
      w->decimator.CloseIfComplete(next_sequence);
      SendDecimated(*w);
      if (changes.changes_size() > 0) {
        v1::WatchResponse response;
        *response.mutable_changes() = changes;
        SendToWatcher(*w, std::move(response));
      }
    }
    EmitEngineEvents(t, first_new, now);
    if (observer) ObserveBatch(m, skip);
    SendAck();
  }

  // Outputs messages of at most max_samples_per_output_message samples each.
  void SendOutputs(int64_t first_sequence, std::span<const int64_t> t, std::span<const DetectorOutput> rows) {
    const size_t chunk = limits.max_samples_per_output_message > 0
                             ? static_cast<size_t>(limits.max_samples_per_output_message)
                             : t.size();
    for (size_t begin = 0; begin < t.size(); begin += chunk) {
      const size_t count = std::min(chunk, t.size() - begin);
      v1::StreamResponse response;
      formats::AppendOutputs(first_sequence + static_cast<int64_t>(begin), t.subspan(begin, count),
                             rows.subspan(begin * detectors, count * detectors), detectors,
                             response.mutable_outputs());
      SendToStream(std::move(response));
    }
  }

  // ------------------------------------------------------------------------------------------
  // Monitoring: one observation per batch, from the outputs of Step (kept apart from Step so
  // that its per-sample path stays as it is; this is one more pass over the batch's outputs).

  void ObserveBatch(int64_t m, int64_t skip) {
    batch_observed = true;
    observation.samples_accepted = m;
    observation.duplicate_samples = skip;
    for (int d = 0; d < detectors; ++d) {
      DetectorBatchObservation& o = observed[d];
      o = DetectorBatchObservation{};
      bool delta_seen = false;
      // Backwards for the "last sample" fields, so the scan of those stops early.
      for (int64_t i = m - 1; i >= 0; --i) {
        const DetectorOutput& out = outputs[static_cast<size_t>(i * detectors + d)];
        if (out.state == DetectorState::kInputInvalid) ++o.invalid_inputs[static_cast<size_t>(out.input_fault)];
        if (!delta_seen && !std::isnan(out.delta)) {
          delta_seen = true;
          o.delta_at_floor = out.delta_at_floor;
          o.delta_zero = out.delta == 0;
        }
        if (is_ekf[d] && out.state == DetectorState::kMonitoring && std::isfinite(out.nis)) {
          o.nis_sum += out.nis;
          ++o.nis_samples;
        }
      }
      o.invalid_inputs[0] = 0;
      const DetectorOutput& last = outputs[static_cast<size_t>((m - 1) * detectors + d)];
      o.last_state = last.state;
      o.covariance_at_bound = !std::isnan(max_covariance[d]) && last.covariance >= max_covariance[d];
    }
    for (const AlarmEvent& e : engine_events) observed[e.detector].alarms_raised += e.kind == AlarmEvent::Kind::kRaised;
    observation.detectors = observed;
  }

  // A batch sent before in full (a resume): nothing stepped.
  void ObserveDuplicates(int64_t n) {
    batch_observed = true;
    observation.samples_accepted = 0;
    observation.duplicate_samples = n;
    observation.detectors = {};
  }

  void SetObserver(std::unique_ptr<SessionObserver> new_observer) {
    observer = std::move(new_observer);
    observed.assign(detectors, {});
    is_ekf.assign(detectors, 0);
    max_covariance.assign(detectors, std::nan(""));
    for (int d = 0; d < detectors; ++d) {
      const DetectorConfig& detector = config.detectors[d];
      is_ekf[d] = std::holds_alternative<EkfResidualConfig>(detector.kind);
      if (const auto* rls = std::get_if<RlsResidualConfig>(&detector.kind)) max_covariance[d] = rls->max_covariance;
    }
  }

  // ------------------------------------------------------------------------------------------
  // Arming

  // The pending live arms took effect on the valid sample at t_b (RunMonitor applies SetArmed
  // before the next sample that steps; a refused sample does not read the arming). An
  // ArmingCommand reproduces that when its time t satisfies: t > t_a (the last valid sample
  // before, so it is not applied earlier) and t <= every configured command due at t_b (they
  // are applied after the live one, inside Step; at an equal time the export lists the live one
  // first, and RunMonitor's sort is stable). t is the midpoint of that interval, rounded up; with
  // no sample before, half a nominal sample period before its upper end.
  void ResolveArms(int64_t t_b) {
    int64_t bound = t_b;
    for (const ArmingCommand& command : config.arming) {
      if ((!any_processed || command.t_ns > max_t_ns) && command.t_ns <= t_b) bound = std::min(bound, command.t_ns);
    }
    int64_t target = 0;
    int64_t lo = 0;
    if (any_processed) {
      target = max_t_ns + (bound - max_t_ns + 1) / 2;
      lo = max_t_ns + 1;
    } else {
      const int64_t half_period = std::max<int64_t>(1, std::llround(0.5e9 / config.sample_rate_hz));
      target = bound - half_period;
      lo = INT64_MIN / 2;
    }
    const double t_s = SecondsConvertingInto(target, lo, bound);
    for (size_t i = first_pending_arm; i < live_arms.size(); ++i) {
      live_arms[i].resolved = true;
      live_arms[i].t_s = t_s;
    }
    first_pending_arm = live_arms.size();
  }

  absl::Status ApplyArm(uint64_t id, const v1::Arm& arm, absl::Time now) {
    if (absl::Status s = CheckAttachment(id); !s.ok()) return s;
    AcceptArm(arm, now);
    return absl::OkStatus();
  }

  // An arming command from the stream or from the journal; answered through the sink.
  void AcceptArm(const v1::Arm& arm, absl::Time now) {
    last_activity = now;
    v1::StreamResponse response;
    v1::ControlResult& result = *response.mutable_control();
    *result.mutable_arm() = arm;
    const int index = arm.detector().empty() ? -1 : monitor->DetectorIndex(arm.detector());
    if (!arm.detector().empty() && index < 0) {
      result.set_ok(false);
      result.set_message(absl::StrCat("unknown detector '", arm.detector().substr(0, limits.max_string_length), "'"));
    } else if (static_cast<int64_t>(controls.size()) >= limits.max_controls_per_session) {
      result.set_ok(false);
      result.set_message(absl::StrCat("controls: the session already holds ", controls.size(),
                                      " controls, the limit (max_controls_per_session)"));
    } else if (absl::Status stored = Journal(now, [&](v1::SessionLogRecord& r) { *r.mutable_arm() = arm; });
               !stored.ok()) {
      result.set_ok(false);
      result.set_message(NotStored("arm", stored));
    } else {
      monitor->SetArmed(index, arm.armed());
      result.set_ok(true);
      result.set_applied_from_sequence(next_sequence);
      v1::ControlRecord& record = controls.emplace_back();
      record.set_applied_from_sequence(next_sequence);
      *record.mutable_arm() = arm;
      *record.mutable_time() = TimestampFromTime(now);
      live_arms.push_back(LiveArm{arm.detector(), arm.armed(), false, 0});
    }
    SendToStream(std::move(response));
  }

  v1::RunConfig EffectiveConfig() const {
    v1::RunConfig effective = request.config();
    effective.clear_arming();
    struct Item {
      int64_t ns;
      int live;  // 0 before 1: a live command precedes the configured ones at the same time
      size_t index;
    };
    std::vector<Item> items;
    for (size_t i = 0; i < config.arming.size(); ++i) items.push_back({config.arming[i].t_ns, 1, i});
    for (size_t i = 0; i < live_arms.size(); ++i) {
      // A command no valid sample followed had no effect: left out.
      if (live_arms[i].resolved) items.push_back({SecondsToNsLikeFormats(live_arms[i].t_s), 0, i});
    }
    std::sort(items.begin(), items.end(), [](const Item& a, const Item& b) {
      return std::tie(a.ns, a.live, a.index) < std::tie(b.ns, b.live, b.index);
    });
    for (const Item& item : items) {
      if (item.live == 1) {
        *effective.add_arming() = request.config().arming(static_cast<int>(item.index));
      } else {
        v1::ArmingCommand* command = effective.add_arming();
        command->set_t_s(live_arms[item.index].t_s);
        command->set_detector(live_arms[item.index].detector);
        command->set_armed(live_arms[item.index].armed);
      }
    }
    return effective;
  }

  // ------------------------------------------------------------------------------------------
  // Acknowledgements

  absl::StatusOr<v1::AlarmEvent> Acknowledge(const v1::Acknowledge& ack, const Caller& caller, absl::Time now) {
    if (state != v1::SESSION_STATE_OPEN) return absl::FailedPreconditionError(ClosedMessage());
    if (ack.by().empty()) return absl::InvalidArgumentError("acknowledge.by: is required");
    if (absl::Status s = CheckLength(ack.by(), limits.max_string_length, "acknowledge.by", "max_string_length");
        !s.ok()) {
      return s;
    }
    if (absl::Status s =
            CheckLength(ack.note(), limits.max_description_length, "acknowledge.note", "max_description_length");
        !s.ok()) {
      return s;
    }
    const uint64_t id = ack.event_id();
    if (id == 0 || id >= next_event_id) return absl::NotFoundError(absl::StrCat("event ", id, " not found"));
    if (events.empty() || id < events.front().id()) {
      return absl::NotFoundError(absl::StrCat("event ", id, " is no longer held (limit max_events_per_session=",
                                              limits.max_events_per_session, ")"));
    }
    const v1::AlarmEvent& raised = events[id - events.front().id()];
    if (raised.kind() != v1::AlarmEvent::KIND_RAISED) {
      return absl::InvalidArgumentError(absl::StrCat("event ", id, " is not a RAISED event (",
                                                     v1::AlarmEvent::Kind_Name(raised.kind()),
                                                     "); acknowledge the episode's RAISED event"));
    }
    if (static_cast<int64_t>(controls.size()) >= limits.max_controls_per_session) {
      return absl::ResourceExhaustedError(absl::StrCat("controls: the session already holds ", controls.size(),
                                                       " controls, the limit (max_controls_per_session)"));
    }
    if (absl::Status stored = Journal(now, [&](v1::SessionLogRecord& r) { *r.mutable_acknowledge() = ack; });
        !stored.ok()) {
      return absl::Status(stored.code(), NotStored("acknowledgement", stored));
    }
    // The caller is answered at once: on disk first (group commit waits here).
    if (absl::Status synced = SyncAndRelease(); !synced.ok()) {
      return absl::Status(synced.code(), NotStored("acknowledgement", synced));
    }
    last_activity = now;
    v1::AlarmEvent event;
    event.set_id(next_event_id++);
    event.set_kind(v1::AlarmEvent::KIND_ACKNOWLEDGED);
    event.set_detector(raised.detector());
    event.set_detector_name(raised.detector_name());
    event.set_direction(raised.direction());
    event.set_flag(raised.flag());
    event.set_start_ns(raised.start_ns());
    event.set_end_ns(raised.start_ns());
    // On the sample clock an acknowledgement happens "after the last processed sample".
    event.set_decided_ns(last_t_ns);
    event.set_decided_sequence(next_sequence - 1);
    event.set_episode_event_id(id);
    event.set_acknowledged_by(ack.by());
    event.set_note(ack.note());
    *event.mutable_time() = TimestampFromTime(now);
    counts.set_alarms_acknowledged(counts.alarms_acknowledged() + 1);
    v1::ControlRecord& record = controls.emplace_back();
    record.set_applied_from_sequence(next_sequence);
    *record.mutable_acknowledge() = ack;
    *record.mutable_time() = TimestampFromTime(now);
    (void)caller;  // who (tenant, token label) is the reactor's log line; `by` is the record
    StoreEvent(event);
    return event;
  }

  void SendEventToAll(const v1::AlarmEvent& event) {
    v1::StreamResponse response;
    *response.mutable_event() = event;
    SendToStream(std::move(response));
    v1::WatchResponse watch;
    *watch.mutable_event() = event;
    SendToWatchers(watch);
    RemoveDroppedWatchers();
  }

  // ------------------------------------------------------------------------------------------
  // Replay (resume) and history (watch)

  // The held outputs of sequences >= from as Outputs messages (split at sequence holes and at
  // max_samples_per_output_message).
  void ReplayOutputs(int64_t from) {
    const size_t chunk = limits.max_samples_per_output_message > 0
                             ? static_cast<size_t>(limits.max_samples_per_output_message)
                             : SIZE_MAX;
    std::vector<int64_t> times;
    std::vector<DetectorOutput> rows;
    int64_t chunk_first = 0;
    auto flush = [&] {
      if (times.empty()) return;
      v1::StreamResponse response;
      formats::AppendOutputs(chunk_first, times, rows, detectors, response.mutable_outputs());
      SendToStream(std::move(response));
      times.clear();
      rows.clear();
    };
    for (int64_t i = ring.LowerBound(from); i < ring.size(); ++i) {
      const int64_t sequence = ring.sequence(i);
      if (!times.empty() && (sequence != chunk_first + static_cast<int64_t>(times.size()) || times.size() >= chunk)) {
        flush();
      }
      if (times.empty()) chunk_first = sequence;
      times.push_back(ring.t_ns(i));
      const auto row = ring.outputs(i);
      rows.insert(rows.end(), row.begin(), row.end());
    }
    flush();
  }

  // Seeds `replay` with the sample before slot `begin` (the ring's last dropped one for slot 0).
  void SeedTracker(int64_t begin, ChangeTracker* replay) const {
    if (begin > 0) {
      replay->Seed(ring.outputs(begin - 1));
    } else if (ring.dropped_any()) {
      replay->Seed(ring.last_dropped_outputs());
    } else {
      replay->Reset();
    }
  }

  // The changes of sequences [from, next_sequence) as DetectorChanges messages, each covering at
  // most max_samples_per_output_message held samples; together they cover the whole range.
  std::vector<v1::DetectorChanges> ReplayChanges(int64_t from) const {
    std::vector<v1::DetectorChanges> messages;
    const int64_t chunk = limits.max_samples_per_output_message > 0 ? limits.max_samples_per_output_message : INT64_MAX;
    const int64_t begin = ring.LowerBound(from);
    ChangeTracker replay(detectors);
    SeedTracker(begin, &replay);
    v1::DetectorChanges current;
    current.set_first_sequence(from);
    int64_t in_chunk = 0;
    for (int64_t i = begin; i < ring.size(); ++i) {
      if (in_chunk == chunk) {
        current.set_last_sequence(ring.sequence(i) - 1);
        messages.push_back(std::move(current));
        current = v1::DetectorChanges();
        current.set_first_sequence(ring.sequence(i));
        in_chunk = 0;
      }
      replay.Step(ring.sequence(i), ring.t_ns(i), ring.outputs(i), &current);
      ++in_chunk;
    }
    current.set_last_sequence(next_sequence - 1);
    messages.push_back(std::move(current));
    return messages;
  }

  absl::StatusOr<uint64_t> Attach(const v1::Attach& attach, StreamSink* new_sink, absl::Time now) {
    if (state != v1::SESSION_STATE_OPEN) return absl::FailedPreconditionError(ClosedMessage());
    if (!attach.session_id().empty() && attach.session_id() != session_id) {
      return absl::InvalidArgumentError(
          absl::StrCat("attach.session_id: '", attach.session_id(), "' is not session ", session_id));
    }
    v1::OutputMode new_mode = attach.mode();
    if (new_mode == v1::OUTPUT_MODE_UNSPECIFIED) new_mode = v1::OUTPUT_MODE_EVERY_SAMPLE;
    if (new_mode != v1::OUTPUT_MODE_EVERY_SAMPLE && new_mode != v1::OUTPUT_MODE_CHANGES) {
      return absl::InvalidArgumentError(absl::StrCat("attach.mode: unknown value ", static_cast<int>(attach.mode())));
    }
    const int64_t processed_through = next_sequence - 1;
    int64_t from = 0;
    if (attach.has_received_outputs()) {
      const int64_t received = attach.received_outputs_through();
      if (received > processed_through) {
        return absl::InvalidArgumentError(absl::StrCat("client claims outputs through ", received,
                                                       " but the session has processed through ",
                                                       processed_through));
      }
      if (received < -1) {
        return absl::InvalidArgumentError(
            absl::StrCat("attach.received_outputs_through: must be >= -1, got ", received));
      }
      from = received + 1;
    }
    if (from < next_sequence && ring.dropped_any() && from <= ring.last_dropped_sequence()) {
      return absl::OutOfRangeError(absl::StrCat(
          "outputs from sequence ", from, " are no longer held; the replay buffer holds ",
          ring.size() > 0 ? absl::StrCat(ring.sequence(0), "..", ring.sequence(ring.size() - 1)) : "nothing",
          " (limit replay_buffer_samples=", limits.replay_buffer_samples, ")"));
    }
    const uint64_t last_event_id = next_event_id - 1;
    const uint64_t received_event = attach.received_event_id();
    if (received_event > last_event_id) {
      return absl::InvalidArgumentError(absl::StrCat("client claims events through id ", received_event,
                                                     " but the session's last event is ", last_event_id));
    }
    const uint64_t first_held_event = events.empty() ? next_event_id : events.front().id();
    if (received_event < last_event_id && received_event + 1 < first_held_event) {
      return absl::OutOfRangeError(absl::StrCat(
          "events after id ", received_event, " are no longer held; the session holds ids ", first_held_event, "..",
          last_event_id, " (limit max_events_per_session=", limits.max_events_per_session, ")"));
    }

    // A resume replays processed samples: they are on disk before anyone is told of them.
    if (absl::Status synced = SyncAndRelease(); !synced.ok()) {
      return absl::UnavailableError(absl::StrCat("session ", session_id, ": ", synced.message()));
    }
    const bool took_over = sink != nullptr;
    if (took_over) {
      sink->End(absl::AbortedError(absl::StrCat("taken over by a new attach from ", attach.client())));
      counts.set_takeovers(counts.takeovers() + 1);
    }
    const bool resumed = had_stream;
    sink = new_sink;
    attachment = next_attachment++;
    mode = new_mode;
    had_stream = true;
    last_activity = now;
    counts.set_attaches(counts.attaches() + 1);
    if (observer) observer->OnAttach(resumed);

    int32_t replayed_events = 0;
    for (const v1::AlarmEvent& event : events) replayed_events += event.id() > received_event;
    v1::StreamResponse response;
    v1::Attached& attached = *response.mutable_attached();
    *attached.mutable_session() = Snapshot();
    attached.set_next_sequence(next_sequence);
    attached.set_resumed(resumed);
    attached.set_took_over(took_over);
    attached.set_replayed_outputs_from(std::min(from, next_sequence));
    attached.set_replayed_events(replayed_events);
    SendToStream(std::move(response));
    if (from < next_sequence) {
      if (mode == v1::OUTPUT_MODE_CHANGES) {
        for (v1::DetectorChanges& changes : ReplayChanges(from)) {
          v1::StreamResponse message;
          *message.mutable_changes() = std::move(changes);
          SendToStream(std::move(message));
        }
      } else {
        ReplayOutputs(from);
      }
    }
    for (const v1::AlarmEvent& event : events) {
      if (event.id() <= received_event) continue;
      v1::StreamResponse message;
      *message.mutable_event() = event;
      SendToStream(std::move(message));
    }
    SendAck();
    return attachment;
  }

  absl::StatusOr<uint64_t> AddWatcher(const v1::WatchRequest& request_, WatchSink* watch_sink) {
    if (state != v1::SESSION_STATE_OPEN) return absl::FailedPreconditionError(ClosedMessage());
    if (!request_.session_id().empty() && request_.session_id() != session_id) {
      return absl::InvalidArgumentError(
          absl::StrCat("watch.session_id: '", request_.session_id(), "' is not session ", session_id));
    }
    if (static_cast<int64_t>(watchers.size()) >= limits.max_watchers_per_session) {
      return absl::ResourceExhaustedError(absl::StrCat("watchers: session ", session_id, " has ", watchers.size(),
                                                       " watchers, the limit is ", limits.max_watchers_per_session,
                                                       " (max_watchers_per_session)"));
    }
    const double rate = request_.max_points_per_second();
    if (!std::isfinite(rate) || rate < 0 || rate > limits.max_watch_points_per_second) {
      return absl::InvalidArgumentError(absl::StrFormat("max_points_per_second: must be in [0, %g], got %g",
                                                        limits.max_watch_points_per_second, rate));
    }
    const double history_s = request_.history_s();
    if (!std::isfinite(history_s) || history_s < 0) {
      return absl::InvalidArgumentError(absl::StrFormat("history_s: must be finite and >= 0, got %g", history_s));
    }
    auto owned = std::make_unique<Watcher>(Watcher{
        next_watcher++, watch_sink,
        Decimator(BucketSamples(config.sample_rate_hz, rate), detectors, channels, request_.include_inputs(),
                  limits.max_samples_per_output_message),
        false, false});
    Watcher& w = *owned;
    watchers.push_back(std::move(owned));
    v1::WatchResponse first;
    *first.mutable_session() = Snapshot();
    SendToWatcher(w, std::move(first));
    if (history_s > 0 && any_processed) SendHistory(w, history_s);
    const uint64_t id = w.id;
    RemoveDroppedWatchers();
    return id;
  }

  void SendHistory(Watcher& w, double history_s) {
    const double span_ns = std::round(history_s * 1e9);
    const int64_t threshold = span_ns < 9e18 ? last_t_ns - static_cast<int64_t>(span_ns) : INT64_MIN;
    int64_t begin = ring.size();
    while (begin > 0 && ring.t_ns(begin - 1) >= threshold) --begin;
    if (begin == 0 && ring.dropped_any() && ring.last_dropped_t_ns() >= threshold) {
      v1::WatchResponse notice;
      notice.mutable_notice()->set_kind(v1::WatchNotice::KIND_HISTORY_TRUNCATED);
      notice.mutable_notice()->set_message(absl::StrFormat(
          "history_s=%g reaches past the replay buffer: it holds %s (limit replay_buffer_samples=%d)", history_s,
          ring.size() > 0 ? absl::StrCat("sequences ", ring.sequence(0), "..", ring.sequence(ring.size() - 1))
                          : "nothing",
          limits.replay_buffer_samples));
      SendToWatcher(w, std::move(notice));
    }
    if (begin == ring.size()) return;
    const int64_t first_sequence = ring.sequence(begin);
    ChangeTracker replay(detectors);
    SeedTracker(begin, &replay);
    v1::DetectorChanges changes;
    changes.set_first_sequence(first_sequence);
    changes.set_last_sequence(next_sequence - 1);
    for (int64_t i = begin; i < ring.size(); ++i) {
      w.decimator.Add(ring.sequence(i), ring.t_ns(i), ring.outputs(i), ring.inputs(i));
      replay.Step(ring.sequence(i), ring.t_ns(i), ring.outputs(i), &changes);
    }
    w.decimator.CloseIfComplete(next_sequence);
    SendDecimated(w);
    if (changes.changes_size() > 0) {
      v1::WatchResponse response;
      *response.mutable_changes() = std::move(changes);
      SendToWatcher(w, std::move(response));
    }
    for (const v1::AlarmEvent& event : events) {
      if (event.decided_sequence() < first_sequence) continue;
      v1::WatchResponse response;
      *response.mutable_event() = event;
      SendToWatcher(w, std::move(response));
    }
  }

  // ------------------------------------------------------------------------------------------
  // Close

  v1::RunSummary Close(v1::SessionState new_state, std::string reason, absl::Time now) {
    if (state != v1::SESSION_STATE_OPEN) return Summary();
    // ABANDONED (the server stops with the run open) is not a decision about the run: with a
    // journal the run stays open on disk and the next start recovers it. A close that cannot be
    // stored still closes here; after a crash the run would come back open, never lose data.
    if (new_state != v1::SESSION_STATE_ABANDONED) {
      (void)Journal(now, [&](v1::SessionLogRecord& r) {
        r.mutable_close()->set_state(new_state);
        r.mutable_close()->set_reason(reason);
      });
    }
    (void)SyncAndRelease();  // the last batches' answers go before the close notice (held is empty after)
    journal.reset();
    engine_events.clear();
    monitor->Finish(&engine_events);
    for (const AlarmEvent& e : engine_events) EmitEvent(FromEngine(e, max_t_sequence, now));
    state = new_state == v1::SESSION_STATE_OPEN || new_state == v1::SESSION_STATE_UNSPECIFIED
                ? v1::SESSION_STATE_CLOSED
                : new_state;
    close_time = now;
    if (static_cast<int64_t>(reason.size()) > limits.max_string_length) reason.resize(limits.max_string_length);
    close_reason = std::move(reason);
    if (observer) {
      observer->OnClose(state);
      observer.reset();
    }
    const std::string message =
        absl::StrCat("session ", session_id, " ", v1::SessionState_Name(state),
                     close_reason.empty() ? "" : ": ", close_reason);
    const v1::Session snapshot = Snapshot();
    for (auto& w : watchers) {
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
    watchers.clear();
    if (sink != nullptr) {
      v1::StreamResponse notice;
      notice.mutable_notice()->set_kind(v1::Notice::KIND_SESSION_CLOSED);
      notice.mutable_notice()->set_message(message);
      sink->Send(std::move(notice));
      sink->End(absl::OkStatus());
      sink = nullptr;
    }
    // The detectors and buffers go; events, counts, configuration and controls stay.
    monitor.reset();
    ring.Release();
    outputs = std::vector<DetectorOutput>();  // frees (`= {}` would keep the capacity)
    engine_events = std::vector<AlarmEvent>();
    return Summary();
  }

  void NotifyDraining(absl::Time deadline) {
    const std::string message =
        absl::StrCat("the server is shutting down; finish or move the run before ", absl::FormatTime(deadline));
    v1::StreamResponse notice;
    notice.mutable_notice()->set_kind(v1::Notice::KIND_DRAINING);
    notice.mutable_notice()->set_message(message);
    *notice.mutable_notice()->mutable_deadline() = TimestampFromTime(deadline);
    SendToStream(std::move(notice));
    v1::WatchResponse watch;
    watch.mutable_notice()->set_kind(v1::WatchNotice::KIND_DRAINING);
    watch.mutable_notice()->set_message(message);
    SendToWatchers(watch);
    RemoveDroppedWatchers();
  }

  size_t ApproximateBytes() const {
    size_t bytes = sizeof(State) + ring.ApproximateBytes() + outputs.capacity() * sizeof(DetectorOutput) +
                   engine_events.capacity() * sizeof(AlarmEvent) + request.SpaceUsedLong();
    bytes += events.size() * (sizeof(v1::AlarmEvent) + 64) + controls.size() * (sizeof(v1::ControlRecord) + 32);
    if (monitor) {
      // The detectors' windows (theta, reference, guard), a few doubles per sample each.
      for (const DetectorConfig& d : config.detectors) {
        int64_t samples = d.delta.theta_samples + d.delta.guard_samples;
        if (const auto* s = std::get_if<SignalResidualConfig>(&d.kind)) samples += s->reference.reference_samples;
        if (const auto* r = std::get_if<RlsResidualConfig>(&d.kind)) samples += r->reference.reference_samples;
        if (const auto* e = std::get_if<EkfResidualConfig>(&d.kind)) samples += e->reference.reference_samples;
        bytes += static_cast<size_t>(samples) * 2 * sizeof(double);
      }
    }
    return bytes;
  }

  // ------------------------------------------------------------------------------------------

  const std::string session_id;
  std::string tenant;
  const SessionLimits limits;
  const v1::CreateSessionRequest request;
  const RunConfig config;  // the core structs of request.config()
  std::string config_sha256;
  const int channels;
  const int detectors;
  std::vector<v1::DetectorInfo> detector_infos;
  absl::flat_hash_map<std::string, int> channel_index;

  std::optional<RunMonitor> monitor;  // released at close
  ReplayBuffer ring;
  ChangeTracker tracker;  // the last processed sample's flags and states

  v1::SessionState state = v1::SESSION_STATE_OPEN;
  const absl::Time create_time;  // the create request's time (recovery: the logged one)
  absl::Time close_time = absl::InfiniteFuture();
  absl::Time last_activity;
  absl::Time last_sample_time = absl::InfinitePast();
  std::string instance;  // the server instance holding the session (Snapshot)
  std::string close_reason;

  int64_t next_sequence = 0;
  v1::SessionCounts counts;
  int64_t alarms_cleared = 0;
  bool any_processed = false;
  int64_t first_t_ns = 0;  // first and last processed sample
  int64_t last_t_ns = 0;
  int64_t max_t_ns = 0;  // the latest valid sample (the one RunMonitor last stepped)
  int64_t max_t_sequence = -1;

  std::deque<v1::AlarmEvent> events;  // in id order, the newest max_events_per_session
  uint64_t next_event_id = 1;
  std::vector<std::array<uint64_t, 2>> open_raised;  // per detector and direction: the open RAISED id

  std::vector<v1::ControlRecord> controls;
  std::vector<LiveArm> live_arms;
  size_t first_pending_arm = 0;

  StreamSink* sink = nullptr;
  uint64_t attachment = 0;
  uint64_t next_attachment = 1;
  v1::OutputMode mode = v1::OUTPUT_MODE_EVERY_SAMPLE;
  bool had_stream = false;

  std::vector<std::unique_ptr<Watcher>> watchers;
  uint64_t next_watcher = 1;

  // Reused per batch (no allocation once grown).
  std::vector<DetectorOutput> outputs;
  std::vector<AlarmEvent> engine_events;
  std::vector<int> column_of_channel;
  std::vector<std::span<const double>> columns;
  std::vector<double> row_inputs;

  // Durability: where inputs go before they take effect (null: an in-memory session); released
  // at close. `replaying` while Recover feeds the journal's own records back.
  std::unique_ptr<SessionJournal> journal;
  bool replaying = false;
  // Group commit (session_journal.h): what the stream is to be told about records not yet on
  // disk waits in `held`, each message with the number of records appended when it was made,
  // and goes out in order once the syncer reports those records durable. Bounded: past
  // kMaxHeld messages the session waits for the disk itself (SyncAndRelease).
  struct Held {
    uint64_t through;
    v1::StreamResponse response;
  };
  static constexpr size_t kMaxHeld = 4096;
  std::deque<Held> held;
  uint64_t appended_records = 0;  // in the journal
  uint64_t durable_through = 0;   // of those, known to be on disk
  absl::Status journal_failure;   // a failed sync: nothing more is told or accepted

  // Monitoring (ObserveBatch); empty without an observer.
  std::unique_ptr<SessionObserver> observer;
  std::vector<DetectorBatchObservation> observed;
  BatchObservation observation;
  bool batch_observed = false;  // this ProcessBatch stepped the detectors
  std::vector<uint8_t> is_ekf;
  std::vector<double> max_covariance;  // RLS detectors' bound, NaN for the others
};

// ---------------------------------------------------------------------------------------------

absl::StatusOr<std::unique_ptr<Session>> Session::Create(std::string session_id, std::string tenant,
                                                         const v1::CreateSessionRequest& request,
                                                         const SessionLimits& limits, absl::Time now) {
  const std::string& run_id = request.run_id();
  if (run_id.empty()) return absl::InvalidArgumentError("run_id: is required");
  if (absl::Status s = CheckLength(run_id, limits.max_run_id_length, "run_id", "max_run_id_length"); !s.ok()) return s;
  for (size_t i = 0; i < run_id.size(); ++i) {
    if (!RunIdChar(run_id[i])) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "run_id: character %d (0x%02x) is not allowed; run ids use [A-Za-z0-9_.:-]", i,
          static_cast<unsigned char>(run_id[i])));
    }
  }
  const v1::RunConfig& proto = request.config();
  if (!proto.run_id().empty() && proto.run_id() != run_id) {
    return absl::InvalidArgumentError(absl::StrCat("config.run_id: '", proto.run_id().substr(0, limits.max_run_id_length),
                                                   "' differs from run_id '", run_id, "'"));
  }
  const v1::RunRecord& record = request.record();
  if (absl::Status s = CheckLength(record.bench(), limits.max_string_length, "record.bench", "max_string_length");
      !s.ok()) {
    return s;
  }
  if (absl::Status s =
          CheckLength(record.operator_name(), limits.max_string_length, "record.operator_name", "max_string_length");
      !s.ok()) {
    return s;
  }
  if (absl::Status s = CheckLength(record.description(), limits.max_description_length, "record.description",
                                   "max_description_length");
      !s.ok()) {
    return s;
  }
  if (absl::Status s = CheckCount(proto.channels_size(), limits.max_channels, "channels", "max_channels"); !s.ok()) {
    return s;
  }
  for (int i = 0; i < proto.channels_size(); ++i) {
    const std::string field = absl::StrCat("channels[", i, "]");
    if (absl::Status s = CheckLength(proto.channels(i).name(), limits.max_string_length, field + ".name",
                                     "max_string_length");
        !s.ok()) {
      return s;
    }
    if (absl::Status s = CheckLength(proto.channels(i).unit(), limits.max_string_length, field + ".unit",
                                     "max_string_length");
        !s.ok()) {
      return s;
    }
  }
  if (absl::Status s = CheckCount(proto.detectors_size(), limits.max_detectors, "detectors", "max_detectors");
      !s.ok()) {
    return s;
  }
  if (absl::Status s = CheckCount(proto.arming_size(), limits.max_arming_commands, "arming", "max_arming_commands");
      !s.ok()) {
    return s;
  }
  absl::StatusOr<RunConfig> core = formats::RunConfigFromProto(proto);
  if (!core.ok()) return core.status();
  if (core->run_id.empty()) core->run_id = run_id;
  // Before RunMonitor::Create, which allocates the windows.
  if (absl::Status s = CheckWindows(*core, limits.max_theta_samples); !s.ok()) return s;
  absl::StatusOr<RunMonitor> monitor = RunMonitor::Create(*core);
  if (!monitor.ok()) return monitor.status();
  auto state = std::make_unique<State>(session_id, limits, request, *std::move(core), *std::move(monitor), now);
  state->tenant = tenant;
  return std::unique_ptr<Session>(new Session(std::move(session_id), std::move(tenant), std::move(state)));
}

Session::Session(std::string session_id, std::string tenant, std::unique_ptr<State> state)
    : session_id_(std::move(session_id)),
      tenant_(std::move(tenant)),
      state_(std::move(state)),
      sync_relay_(std::make_shared<SyncRelay>()) {
  absl::MutexLock lock(&sync_relay_->mu);
  sync_relay_->session = this;
}

Session::~Session() {
  // A sync report that is running waits for this; one that comes later finds no session.
  absl::MutexLock lock(&sync_relay_->mu);
  sync_relay_->session = nullptr;
}

bool Session::SameRequest(const v1::CreateSessionRequest& request) const {
  absl::MutexLock lock(&mu_);
  const v1::CreateSessionRequest& mine = state_->request;
  return request.run_id() == mine.run_id() &&
         DeterministicBytes(request.record()) == DeterministicBytes(mine.record()) &&
         DeterministicBytes(request.config()) == DeterministicBytes(mine.config());
}

absl::StatusOr<uint64_t> Session::Attach(const v1::Attach& attach, StreamSink* sink, const Caller& caller,
                                         absl::Time now) {
  (void)caller;  // the reactor logs who attached; the session keeps no identity
  absl::MutexLock lock(&mu_);
  return state_->Attach(attach, sink, now);
}

void Session::Detach(uint64_t attachment) {
  absl::MutexLock lock(&mu_);
  if (state_->attachment != attachment) return;
  state_->sink = nullptr;
  state_->held.clear();  // the next attach replays from the buffer what this stream was not told
}

absl::Status Session::ProcessBatch(uint64_t attachment, const v1::SampleBatch& batch, absl::Time now) {
  absl::MutexLock lock(&mu_);
  State& s = *state_;
  if (!s.observer) return s.ProcessBatch(attachment, batch, now);
  const auto start = std::chrono::steady_clock::now();
  s.batch_observed = false;
  absl::Status status = s.ProcessBatch(attachment, batch, now);
  if (s.batch_observed && s.observer) {
    s.observation.processing_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    s.observer->OnBatch(s.observation);
  }
  return status;
}

absl::Status Session::ApplyArm(uint64_t attachment, const v1::Arm& arm, const Caller& caller, absl::Time now) {
  (void)caller;
  absl::MutexLock lock(&mu_);
  return state_->ApplyArm(attachment, arm, now);
}

absl::Status Session::ApplyAcknowledge(uint64_t attachment, const v1::Acknowledge& ack, const Caller& caller,
                                       absl::Time now) {
  absl::MutexLock lock(&mu_);
  State& s = *state_;
  if (absl::Status status = s.CheckAttachment(attachment); !status.ok()) return status;
  s.last_activity = now;
  absl::StatusOr<v1::AlarmEvent> event = s.Acknowledge(ack, caller, now);
  v1::StreamResponse response;
  v1::ControlResult& result = *response.mutable_control();
  *result.mutable_acknowledge() = ack;
  result.set_ok(event.ok());
  if (event.ok()) {
    result.set_applied_from_sequence(s.next_sequence);
  } else {
    result.set_message(std::string(event.status().message()));
  }
  s.SendToStream(std::move(response));
  if (event.ok()) s.SendEventToAll(*event);
  return absl::OkStatus();
}

absl::StatusOr<v1::AlarmEvent> Session::Acknowledge(const v1::Acknowledge& ack, const Caller& caller,
                                                    absl::Time now) {
  absl::MutexLock lock(&mu_);
  absl::StatusOr<v1::AlarmEvent> event = state_->Acknowledge(ack, caller, now);
  if (event.ok()) state_->SendEventToAll(*event);
  return event;
}

v1::RunSummary Session::Close(v1::SessionState state, std::string reason, absl::Time now) {
  absl::MutexLock lock(&mu_);
  return state_->Close(state, std::move(reason), now);
}

absl::StatusOr<uint64_t> Session::AddWatcher(const v1::WatchRequest& request, WatchSink* sink, absl::Time now) {
  (void)now;  // watching is not activity: it does not keep an idle session open
  absl::MutexLock lock(&mu_);
  return state_->AddWatcher(request, sink);
}

void Session::RemoveWatcher(uint64_t watcher) {
  absl::MutexLock lock(&mu_);
  auto& watchers = state_->watchers;
  watchers.erase(std::remove_if(watchers.begin(), watchers.end(), [watcher](const auto& w) { return w->id == watcher; }),
                 watchers.end());
}

void Session::NotifyDraining(absl::Time deadline) {
  absl::MutexLock lock(&mu_);
  state_->NotifyDraining(deadline);
}

v1::Session Session::Snapshot() const {
  absl::MutexLock lock(&mu_);
  return state_->Snapshot();
}

v1::RunSummary Session::Summary() const {
  absl::MutexLock lock(&mu_);
  return state_->Summary();
}

v1::RunExport Session::Export(const std::string& build_version) const {
  absl::MutexLock lock(&mu_);
  v1::RunExport bundle;
  *bundle.mutable_summary() = state_->Summary();
  bundle.set_build_version(build_version);
  *bundle.mutable_effective_config() = state_->EffectiveConfig();
  bundle.set_effective_config_sha256(Sha256Hex(DeterministicBytes(bundle.effective_config())));
  for (const v1::ControlRecord& record : state_->controls) *bundle.add_controls() = record;
  return bundle;
}

const std::string& Session::run_id() const {
  // The request is const after creation: no lock needed for a reference into it.
  return state_->request.run_id();
}

const std::string& Session::bench() const {
  // Const after creation, like the run id.
  return state_->request.record().bench();
}

absl::Time Session::create_time() const {
  // Const after creation.
  return state_->create_time;
}

v1::SessionState Session::state() const {
  absl::MutexLock lock(&mu_);
  return state_->state;
}

bool Session::open() const {
  absl::MutexLock lock(&mu_);
  return state_->state == v1::SESSION_STATE_OPEN;
}

absl::Time Session::last_activity() const {
  absl::MutexLock lock(&mu_);
  return state_->last_activity;
}

absl::Time Session::close_time() const {
  absl::MutexLock lock(&mu_);
  return state_->close_time;
}

int Session::detector_count() const { return state_->detectors; }

double Session::sample_rate_hz() const {
  // The core configuration is const after creation, like the request.
  return state_->config.sample_rate_hz;
}

void Session::SetInstance(std::string instance) {
  absl::MutexLock lock(&mu_);
  state_->instance = std::move(instance);
}

void Session::SetJournal(std::unique_ptr<SessionJournal> journal) {
  absl::MutexLock lock(&mu_);
  State& s = *state_;
  s.journal = std::move(journal);
  if (s.journal == nullptr) return;
  // What the journal holds when it is handed over is on disk (Open and OpenForAppend sync).
  s.appended_records = s.journal->appended();
  s.durable_through = s.appended_records;
  s.journal->SetSyncedCallback([relay = sync_relay_](uint64_t through, const absl::Status& status) {
    absl::MutexLock relay_lock(&relay->mu);
    if (relay->session != nullptr) relay->session->OnJournalSynced(through, status);
  });
}

void Session::OnJournalSynced(uint64_t through, const absl::Status& status) {
  absl::MutexLock lock(&mu_);
  if (state_->journal != nullptr) state_->OnSynced(through, status);
}

absl::StatusOr<std::unique_ptr<Session>> Session::Recover(std::span<const v1::SessionLogRecord> records,
                                                          const SessionLimits& limits, absl::Time now) {
  if (records.empty() || !records[0].has_create()) {
    return absl::DataLossError("session log: the first record is not the session's create");
  }
  const v1::SessionLogCreate& create = records[0].create();
  absl::StatusOr<std::unique_ptr<Session>> created =
      Create(create.session_id(), create.tenant(), create.request(), limits, TimeFromTimestamp(records[0].time()));
  if (!created.ok()) {
    return absl::Status(created.status().code(), absl::StrCat("session log of ", create.session_id(),
                                                              ": its create no longer passes: ",
                                                              created.status().message()));
  }
  std::unique_ptr<Session> session = *std::move(created);
  {
    absl::MutexLock lock(&session->mu_);
    State& s = *session->state_;
    s.replaying = true;
    for (size_t i = 1; i < records.size(); ++i) {
      const v1::SessionLogRecord& record = records[i];
      const absl::Time at = TimeFromTimestamp(record.time());
      if (s.state != v1::SESSION_STATE_OPEN) {
        return absl::DataLossError(absl::StrCat("session log of ", create.session_id(), ": record ", i,
                                                " follows the close"));
      }
      switch (record.input_case()) {
        case v1::SessionLogRecord::kBatch: s.AcceptBatch(record.batch(), at); break;
        case v1::SessionLogRecord::kArm: s.AcceptArm(record.arm(), at); break;
        case v1::SessionLogRecord::kAcknowledge:
          // It was accepted live, so it is accepted again: the same checks on the same state.
          (void)s.Acknowledge(record.acknowledge(), Caller{}, at);
          break;
        case v1::SessionLogRecord::kClose: s.Close(record.close().state(), record.close().reason(), at); break;
        default:
          return absl::DataLossError(absl::StrCat("session log of ", create.session_id(), ": record ", i,
                                                  " holds no input (or one this build does not know)"));
      }
    }
    s.replaying = false;
    // Batches and arming come only from a stream: the next attach is a resume.
    for (const v1::SessionLogRecord& record : records) s.had_stream |= record.has_batch() || record.has_arm();
    if (s.state == v1::SESSION_STATE_OPEN) s.last_activity = now;  // idle time starts again
  }
  return session;
}

void Session::SetObserver(std::unique_ptr<SessionObserver> observer) {
  absl::MutexLock lock(&mu_);
  state_->SetObserver(std::move(observer));
}

std::vector<std::string> Session::detector_kinds() const {
  // The detector infos are fixed at creation, like the request.
  std::vector<std::string> kinds;
  for (const v1::DetectorInfo& info : state_->detector_infos) kinds.push_back(info.kind());
  return kinds;
}

Session::StreamActivity Session::Activity() const {
  absl::MutexLock lock(&mu_);
  const State& s = *state_;
  StreamActivity activity;
  activity.open = s.state == v1::SESSION_STATE_OPEN;
  activity.attached = s.sink != nullptr;
  activity.last_activity = s.last_activity;
  activity.samples_processed = s.counts.samples_processed();
  activity.first_t_ns = s.first_t_ns;
  activity.last_t_ns = s.last_t_ns;
  activity.declared_rate_hz = s.config.sample_rate_hz;
  return activity;
}

size_t Session::ApproximateBytes() const {
  absl::MutexLock lock(&mu_);
  return state_->ApproximateBytes();
}

}  // namespace hotfire::server
