#include "hotfire/server/session.h"

#include <openssl/evp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/string_view.h"
#include "change_tracker.h"
#include "google/protobuf/io/coded_stream.h"
#include "google/protobuf/io/zero_copy_stream_impl_lite.h"
#include "hotfire/detector_kind.h"
#include "hotfire/formats/outputs_proto.h"
#include "hotfire/protocol/batch_shape.h"
#include "hotfire/run_monitor.h"
#include "hotfire/server/arming_log.h"
#include "hotfire/server/batch_observer.h"
#include "hotfire/server/create_request_validation.h"
#include "hotfire/server/event_log.h"
#include "hotfire/server/proto_time.h"
#include "hotfire/server/reply_gate.h"
#include "hotfire/server/session_journal.h"
#include "hotfire/server/stream_attachment.h"
#include "hotfire/server/watcher_set.h"
#include "hotfire/units.h"
#include "replay_buffer.h"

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

std::vector<v1::DetectorInfo> DetectorInfos(const RunConfig& config, const RunMonitor& monitor) {
  std::vector<v1::DetectorInfo> infos;
  for (int d = 0; d < monitor.detector_count(); ++d) {
    v1::DetectorInfo& info = infos.emplace_back();
    info.set_name(monitor.detector(d).name());
    info.set_kind(std::string(DetectorKindName(config.detectors[d])));
    info.set_s1_flag(monitor.detector(d).flag_names().s1);
    info.set_s2_flag(monitor.detector(d).flag_names().s2);
    info.set_residual_unit(ResidualUnit(config, config.detectors[d]));
    info.set_evidence(std::string(FlagEvidenceName(EvidenceOf(config, d))));
    info.set_s1_meaning(config.detectors[d].s1_meaning);
    if (UsesCusum(KindOf(config.detectors[d]))) info.set_threshold_factor(monitor.config().detectors[d].cusum.lambda);
    info.set_s2_meaning(config.detectors[d].s2_meaning);
  }
  return infos;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// What never changes after creation: read without the lock.

struct Session::Definition {
  Definition(std::string id, std::string tenant_name, const SessionLimits& session_limits,
             v1::CreateSessionRequest create_request, RunConfig core, protocol::BatchShape batch_shape,
             const RunMonitor& monitor, absl::Time now)
      : session_id(std::move(id)),
        tenant(std::move(tenant_name)),
        limits(session_limits),
        request(std::move(create_request)),
        config(std::move(core)),
        config_sha256(Sha256Hex(DeterministicBytes(request.config()))),
        channels(static_cast<int>(config.channels.size())),
        detectors(monitor.detector_count()),
        detector_infos(DetectorInfos(config, monitor)),
        shape(std::move(batch_shape)),
        create_time(now) {}

  const std::string session_id;
  const std::string tenant;
  const SessionLimits limits;
  const v1::CreateSessionRequest request;
  const RunConfig config;  // the core structs of request.config()
  const std::string config_sha256;
  const int channels;
  const int detectors;
  const std::vector<v1::DetectorInfo> detector_infos;
  const protocol::BatchShape shape;  // the batch rules for config.channels and limits.max_batch_samples
  const absl::Time create_time;  // the create request's time (recovery: the logged one)
};

// ---------------------------------------------------------------------------------------------
// What changes, behind the session's mutex: the detectors and buffers, and the parts (event log,
// arming log, stream attachment, watchers, observer, journal) composed here.

struct Session::State {
  State(const Definition& definition, RunMonitor run_monitor, absl::Time now)
      : def(definition),
        monitor(std::move(run_monitor)),
        ring(def.limits.replay_buffer_samples, def.channels, def.detectors),
        tracker(def.detectors),
        last_activity(now),
        events(def.detector_infos, def.limits.max_events_per_session),
        arming(def.config.arming, def.config.sample_rate_hz),
        stream(def.session_id),
        watchers(def.session_id, def.limits, def.config.sample_rate_hz, def.detectors, def.channels) {
    column_of_channel.resize(def.channels);
    columns.resize(def.channels);
    row_inputs.resize(def.channels);
  }

  // ------------------------------------------------------------------------------------------
  // Messages

  std::string ClosedMessage() const { return absl::StrCat("session ", def.session_id, " is closed"); }

  v1::Session Snapshot() const {
    v1::Session s;
    s.set_session_id(def.session_id);
    s.set_run_id(def.request.run_id());
    s.set_tenant(def.tenant);
    s.set_state(state);
    *s.mutable_record() = def.request.record();
    *s.mutable_config() = def.request.config();
    s.set_config_sha256(def.config_sha256);
    *s.mutable_create_time() = TimestampFromTime(def.create_time);
    if (state != v1::SESSION_STATE_OPEN) *s.mutable_close_time() = TimestampFromTime(close_time);
    for (const v1::DetectorInfo& info : def.detector_infos) *s.add_detectors() = info;
    s.set_next_sequence(next_sequence);
    s.set_attached(stream.sink() != nullptr);
    *s.mutable_counts() = counts;
    s.set_open_alarms(static_cast<int32_t>(events.open_alarms()));
    s.set_watchers(static_cast<int32_t>(watchers.size()));
    if (any_processed) *s.mutable_last_sample_time() = TimestampFromTime(last_sample_time);
    s.set_instance(instance);
    return s;
  }

  v1::RunSummary Summary() const {
    v1::RunSummary summary;
    *summary.mutable_session() = Snapshot();
    for (const v1::AlarmEvent& event : events.held()) *summary.add_alarms() = event;
    summary.set_first_t_ns(first_t_ns);
    summary.set_last_t_ns(last_t_ns);
    summary.set_close_reason(close_reason);
    return summary;
  }

  void SendToStream(v1::StreamResponse response) {
    if (stream.sink() == nullptr) return;
    if (GroupCommit() && replies.MustHold()) {
      if (replies.Hold(std::move(response))) (void)SyncAndRelease();
      return;
    }
    stream.sink()->Send(std::move(response));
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
      replies.Clear();
      stream.End(absl::UnavailableError(absl::StrCat(
          "session ", def.session_id, ": ", journal_failure.message(),
          "; nothing after the last acknowledgement is kept: restart hotfired to recover the run from its log")));
      return;
    }
    replies.Release(through, [this](v1::StreamResponse response) {
      if (stream.sink() != nullptr) stream.sink()->Send(std::move(response));
    });
  }

  // Waits here for every appended record to reach the disk, then sends what was held: for the
  // answers that cannot wait for the syncer (an attach, an out-of-band acknowledgement, close).
  absl::Status SyncAndRelease() {
    if (!GroupCommit()) return absl::OkStatus();
    if (!journal_failure.ok()) return journal_failure;
    if (replies.AllDurable()) return absl::OkStatus();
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

  // ------------------------------------------------------------------------------------------
  // Events

  // The engine's events of this batch: ids, the sink, the watchers. `t` are the batch's new
  // sample times, the first with sequence `first_sequence`.
  void EmitEngineEvents(std::span<const int64_t> t, int64_t first_sequence, absl::Time now) {
    size_t cursor = 0;
    for (const AlarmEvent& e : engine_events) {
      // Events come in sample order; the deciding sample is the first (valid) one at decided_ns.
      while (cursor < t.size() && t[cursor] != e.decided_ns) ++cursor;
      const int64_t sequence = cursor < t.size() ? first_sequence + static_cast<int64_t>(cursor) : max_t_sequence;
      EmitEngineEvent(e, sequence, now);
    }
  }

  void EmitEngineEvent(const AlarmEvent& e, int64_t decided_sequence, absl::Time now) {
    const v1::AlarmEvent event = events.AddFromEngine(e, decided_sequence, now);
    if (event.kind() == v1::AlarmEvent::KIND_RAISED) counts.set_alarms_raised(counts.alarms_raised() + 1);
    SendEvent(event);
  }

  // To the stream and the watchers (a dropped watcher stays until RemoveDropped).
  void SendEvent(const v1::AlarmEvent& event) {
    v1::StreamResponse response;
    *response.mutable_event() = event;
    SendToStream(std::move(response));
    v1::WatchResponse watch;
    *watch.mutable_event() = event;
    watchers.SendToAll(watch);
  }

  // ------------------------------------------------------------------------------------------
  // Batches

  absl::Status CheckAttachment(uint64_t id) const {
    if (state != v1::SESSION_STATE_OPEN) return absl::FailedPreconditionError(ClosedMessage());
    return stream.Check(id);
  }

  void Reject(const v1::SampleBatch& batch, v1::BatchRejected::Reason reason, std::string message, bool consumed) {
    // Stream activity is counted in the life of the server that saw it, not again in a replay.
    if (!replaying) counts.set_batches_rejected(counts.batches_rejected() + 1);
    observer.OnBatchRejected(reason, batch.t_ns_size());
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
    return AppendToJournal(record);
  }

  // A batch's record, without copying the batch into it: the record borrows the batch while it
  // is appended (protobuf's unsafe_arena_ pair: set a pointer, then release it unowned).
  absl::Status JournalBatch(const v1::SampleBatch& batch, absl::Time now) {
    if (journal == nullptr || replaying) return absl::OkStatus();
    if (!journal_failure.ok()) return journal_failure;
    v1::SessionLogRecord record;
    *record.mutable_time() = TimestampFromTime(now);
    record.unsafe_arena_set_allocated_batch(const_cast<v1::SampleBatch*>(&batch));
    absl::Status appended = AppendToJournal(record);
    (void)record.unsafe_arena_release_batch();  // the caller's again, never freed by the record
    return appended;
  }

  absl::Status AppendToJournal(const v1::SessionLogRecord& record) {
    absl::Status appended = journal->Append(record);
    if (appended.ok()) {
      replies.RecordAppended();
      if (journal->group_commit()) journal->RequestSync();
    }
    return appended;
  }

  static std::string NotStored(absl::string_view what, const absl::Status& status) {
    return absl::StrCat(what, " not stored in the session log, so not applied (", status.message(),
                        "); send it again later");
  }

  // A batch from the stream or from the journal: checks, then steps or rejects it. Replies only
  // through the sink, so it never fails. With `sliced`, a well-formed batch whose new samples
  // take more than one slice (SliceSamples) steps only its first slice here and is left in
  // `pending` for ContinuePending; otherwise it is processed whole.
  void AcceptBatch(const v1::SampleBatch& batch, absl::Time now, bool sliced = false) {
    last_activity = now;
    const int64_t n = batch.t_ns_size();
    const int64_t first = batch.first_sequence();
    if (std::optional<protocol::BatchProblem> problem = def.shape.CheckSize(batch)) {
      Reject(batch, problem->reason, std::move(problem->message), false);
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
      observer.ObserveDuplicates(n);
      SendAck();
      return;
    }
    // New samples: the batch changes the session (processed, or its sequence numbers consumed).
    if (absl::Status stored = JournalBatch(batch, now); !stored.ok()) {
      Reject(batch, v1::BatchRejected::REASON_NOT_DURABLE, NotStored("batch", stored), false);
      return;
    }
    watchers.BeginBatch();
    if (std::optional<protocol::BatchProblem> problem = def.shape.CheckColumns(batch, column_of_channel)) {
      // The new sequence numbers are consumed: the detectors never see these samples.
      const int64_t fresh = first + n - next_sequence;
      next_sequence = first + n;
      counts.set_samples_rejected(counts.samples_rejected() + fresh);
      Reject(batch, problem->reason, std::move(problem->message), true);
      watchers.SendComplete(next_sequence);
      watchers.RemoveDropped();
      return;
    }
    const int64_t end = sliced ? std::min(n, next_sequence - first + SliceSamples()) : n;
    Step(batch, first, n, end, now, /*first_slice=*/true);
    watchers.RemoveDropped();
    if (end < n) pending = PendingBatch{&batch, first, n, now};
  }

  // ------------------------------------------------------------------------------------------
  // Slices: a large batch is stepped a bounded number of samples at a time (session_limits.h,
  // slice_detector_steps), so that no caller holds a thread (a gRPC reaction) for a whole batch.

  struct PendingBatch {
    const v1::SampleBatch* batch = nullptr;  // sliced_batch, or a caller's batch while it waits
    int64_t first = 0;
    int64_t n = 0;
    absl::Time now;
  };

  int64_t SliceSamples() const {
    return std::max<int64_t>(1, def.limits.slice_detector_steps / std::max(1, def.detectors));
  }

  bool has_pending() const { return pending.batch != nullptr; }

  // The batch's last slice was stepped: its observation goes out, its storage is kept for the next.
  void EndPending() {
    observer.End(pending_seconds);
    pending_seconds = 0;
    sliced_batch.Clear();
  }

  // Before any other input: the pending batch's remaining slices, at once (rare: an input that
  // does not come from the stream that is feeding the batch, or a take-over).
  void FinishPending() {
    if (!has_pending()) return;
    ContinuePending(/*whole=*/true);
    EndPending();
  }

  // Steps the pending batch's next slice (all of it with `whole`); true while some is left.
  bool ContinuePending(bool whole = false) {
    if (!has_pending()) return false;
    const PendingBatch p = pending;
    const int64_t end = whole ? p.n : std::min(p.n, next_sequence - p.first + SliceSamples());
    pending = PendingBatch{};
    Step(*p.batch, p.first, p.n, end, p.now, /*first_slice=*/false);
    watchers.RemoveDropped();
    if (end < p.n) pending = p;
    return has_pending();
  }

  // The new part of a well-formed batch, up to index `end` (n: all of it): steps the detectors,
  // keeps the buffers, sends. The first slice of a batch counts its resent samples; the last one
  // counts the batch and acknowledges it.
  void Step(const v1::SampleBatch& batch, int64_t first, int64_t n, int64_t end, absl::Time now, bool first_slice) {
    const int64_t offset = next_sequence - first;  // where this slice starts in the batch
    const int64_t skip = first_slice ? offset : 0;  // samples of the batch sent before
    const int64_t m = end - offset;
    if (!replaying) counts.set_duplicate_samples(counts.duplicate_samples() + skip);
    const std::span<const int64_t> t(batch.t_ns().data() + offset, static_cast<size_t>(m));
    for (int c = 0; c < def.channels; ++c) {
      columns[c] = std::span<const double>(batch.columns(column_of_channel[c]).values().data() + offset,
                                           static_cast<size_t>(m));
    }
    outputs.clear();
    engine_events.clear();
    monitor->StepBatch(t, columns, &outputs, &engine_events);

    const int64_t first_new = next_sequence;
    const bool changes_to_stream = stream.sink() != nullptr && stream.mode() == v1::OUTPUT_MODE_CHANGES;
    const bool want_changes = changes_to_stream || !watchers.empty();
    v1::DetectorChanges changes;
    changes.set_first_sequence(first_new);
    changes.set_last_sequence(first + end - 1);
    for (int64_t i = 0; i < m; ++i) {
      const int64_t t_ns = t[i];
      // RunMonitor refuses a sample whose time does not increase; only the others move time on.
      if (!any_processed || t_ns > max_t_ns) {
        if (arming.has_pending()) arming.Resolve(t_ns, any_processed ? std::optional<int64_t>(max_t_ns) : std::nullopt);
        max_t_ns = t_ns;
        max_t_sequence = first_new + i;
        if (!any_processed) first_t_ns = t_ns;
        any_processed = true;
      }
    }
    int64_t invalid = 0;
    for (const DetectorOutput& o : outputs) invalid += o.state == DetectorState::kInputInvalid;
    // The ring takes the slice in one call (block copies); the tracker and the watchers need the
    // samples one by one only when someone wants the changes or the decimated series: otherwise
    // the tracker only has to remember the slice's last row.
    ring.AppendBatch(first_new, t, columns, outputs);
    if (want_changes) {
      for (int64_t i = 0; i < m; ++i) {
        tracker.Step(first_new + i, t[i], RowOf(i), &changes);
      }
    } else {
      tracker.Seed(RowOf(m - 1));
    }
    if (!watchers.empty()) {
      for (int64_t i = 0; i < m; ++i) {
        for (int c = 0; c < def.channels; ++c) row_inputs[c] = columns[c][i];
        watchers.AddSample(first_new + i, t[i], RowOf(i), row_inputs);
      }
    }
    last_t_ns = t[m - 1];
    next_sequence = first + end;
    counts.set_samples_processed(counts.samples_processed() + m);
    if (end == n) counts.set_batches_processed(counts.batches_processed() + 1);
    counts.set_invalid_input_samples(counts.invalid_input_samples() + invalid);
    last_sample_time = now;

    if (stream.sink() != nullptr) {
      if (changes_to_stream) {
        v1::StreamResponse response;
        *response.mutable_changes() = changes;
        SendToStream(std::move(response));
      } else {
        SendOutputs(first_new, t, outputs);
      }
    }
    // Watchers: complete buckets, then the exact changes; the events follow for everyone.
    watchers.SendComplete(next_sequence, &changes);
    EmitEngineEvents(t, first_new, now);
    observer.Observe(outputs, engine_events, m, skip);
    if (end == n) SendAck();  // one acknowledgement per batch, after its last slice
  }

  // Sample i's row of the slice just stepped (`outputs`).
  std::span<const DetectorOutput> RowOf(int64_t i) const {
    return {outputs.data() + i * def.detectors, static_cast<size_t>(def.detectors)};
  }

  // Outputs messages of at most max_samples_per_output_message samples each.
  void SendOutputs(int64_t first_sequence, std::span<const int64_t> t, std::span<const DetectorOutput> rows) {
    const int32_t max_samples = def.limits.max_samples_per_output_message;
    const size_t chunk = max_samples > 0 ? static_cast<size_t>(max_samples) : t.size();
    for (size_t begin = 0; begin < t.size(); begin += chunk) {
      const size_t count = std::min(chunk, t.size() - begin);
      v1::StreamResponse response;
      formats::AppendOutputs(first_sequence + static_cast<int64_t>(begin), t.subspan(begin, count),
                             rows.subspan(begin * def.detectors, count * def.detectors), def.detectors,
                             response.mutable_outputs());
      SendToStream(std::move(response));
    }
  }

  // ------------------------------------------------------------------------------------------
  // Arming

  // An arming command from the stream or from the journal; answered through the sink.
  void AcceptArm(const v1::Arm& arm, absl::Time now) {
    last_activity = now;
    v1::StreamResponse response;
    v1::ControlResult& result = *response.mutable_control();
    *result.mutable_arm() = arm;
    const int index = arm.detector().empty() ? -1 : monitor->DetectorIndex(arm.detector());
    if (!arm.detector().empty() && index < 0) {
      result.set_ok(false);
      result.set_message(
          absl::StrCat("unknown detector '", arm.detector().substr(0, def.limits.max_string_length), "'"));
    } else if (absl::Status full = CheckControlRoom(); !full.ok()) {
      result.set_ok(false);
      result.set_message(std::string(full.message()));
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
      arming.Add(arm.detector(), arm.armed());
    }
    SendToStream(std::move(response));
  }

  // Arms and acknowledgements share max_controls_per_session (they are kept for the export).
  absl::Status CheckControlRoom() const {
    if (static_cast<int64_t>(controls.size()) < def.limits.max_controls_per_session) return absl::OkStatus();
    return absl::ResourceExhaustedError(absl::StrCat("controls: the session already holds ", controls.size(),
                                                     " controls, the limit (max_controls_per_session)"));
  }

  // ------------------------------------------------------------------------------------------
  // Acknowledgements

  absl::StatusOr<v1::AlarmEvent> Acknowledge(const v1::Acknowledge& ack, absl::Time now) {
    const SessionLimits& limits = def.limits;
    if (state != v1::SESSION_STATE_OPEN) return absl::FailedPreconditionError(ClosedMessage());
    if (ack.by().empty()) return absl::InvalidArgumentError("acknowledge.by: is required");
    if (absl::Status s = CheckStringLength(ack.by(), limits.max_string_length, "acknowledge.by", "max_string_length");
        !s.ok()) {
      return s;
    }
    if (absl::Status s = CheckStringLength(ack.note(), limits.max_description_length, "acknowledge.note",
                                           "max_description_length");
        !s.ok()) {
      return s;
    }
    absl::StatusOr<v1::AlarmEvent> raised = events.RaisedForAcknowledge(ack.event_id());
    if (!raised.ok()) return raised.status();
    if (absl::Status full = CheckControlRoom(); !full.ok()) return full;
    if (absl::Status stored = Journal(now, [&](v1::SessionLogRecord& r) { *r.mutable_acknowledge() = ack; });
        !stored.ok()) {
      return absl::Status(stored.code(), NotStored("acknowledgement", stored));
    }
    // The caller is answered at once: on disk first (group commit waits here).
    if (absl::Status synced = SyncAndRelease(); !synced.ok()) {
      return absl::Status(synced.code(), NotStored("acknowledgement", synced));
    }
    last_activity = now;
    // On the sample clock an acknowledgement happens "after the last processed sample".
    v1::AlarmEvent event = events.AddAcknowledged(*raised, ack, last_t_ns, next_sequence - 1, now);
    counts.set_alarms_acknowledged(counts.alarms_acknowledged() + 1);
    v1::ControlRecord& record = controls.emplace_back();
    record.set_applied_from_sequence(next_sequence);
    *record.mutable_acknowledge() = ack;
    *record.mutable_time() = TimestampFromTime(now);
    return event;
  }

  void SendEventToAll(const v1::AlarmEvent& event) {
    SendEvent(event);
    watchers.RemoveDropped();
  }

  // ------------------------------------------------------------------------------------------
  // Replay (resume) and history (watch)

  HeldOutputs HeldRange() const {
    HeldOutputs held_outputs;
    if (ring.size() > 0) {
      held_outputs.first = ring.sequence(0);
      held_outputs.last = ring.sequence(ring.size() - 1);
    }
    held_outputs.dropped_any = ring.dropped_any();
    held_outputs.last_dropped_sequence = ring.last_dropped_sequence();
    held_outputs.capacity = def.limits.replay_buffer_samples;
    return held_outputs;
  }

  // The held outputs of sequences >= from as Outputs messages (split at sequence holes and at
  // max_samples_per_output_message).
  void ReplayOutputs(int64_t from) {
    const int32_t max_samples = def.limits.max_samples_per_output_message;
    const size_t chunk = max_samples > 0 ? static_cast<size_t>(max_samples) : SIZE_MAX;
    std::vector<int64_t> times;
    std::vector<DetectorOutput> rows;
    int64_t chunk_first = 0;
    auto flush = [&] {
      if (times.empty()) return;
      v1::StreamResponse response;
      formats::AppendOutputs(chunk_first, times, rows, def.detectors, response.mutable_outputs());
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
    const int32_t max_samples = def.limits.max_samples_per_output_message;
    const int64_t chunk = max_samples > 0 ? max_samples : INT64_MAX;
    const int64_t begin = ring.LowerBound(from);
    ChangeTracker replay(def.detectors);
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
    absl::StatusOr<ResumePlan> plan = stream.Plan(attach, next_sequence, HeldRange(), events);
    if (!plan.ok()) return plan.status();

    // A resume replays processed samples: they are on disk before anyone is told of them.
    if (absl::Status synced = SyncAndRelease(); !synced.ok()) {
      return absl::UnavailableError(absl::StrCat("session ", def.session_id, ": ", synced.message()));
    }
    const StreamAttachment::Attached attached_now = stream.Attach(new_sink, plan->mode, attach.client());
    if (attached_now.took_over) counts.set_takeovers(counts.takeovers() + 1);
    last_activity = now;
    counts.set_attaches(counts.attaches() + 1);
    observer.OnAttach(attached_now.resumed);

    const uint64_t received_event = plan->replay_events_after;
    int32_t replayed_events = 0;
    for (const v1::AlarmEvent& event : events.held()) replayed_events += event.id() > received_event;
    v1::StreamResponse response;
    v1::Attached& attached = *response.mutable_attached();
    *attached.mutable_session() = Snapshot();
    attached.set_next_sequence(next_sequence);
    attached.set_resumed(attached_now.resumed);
    attached.set_took_over(attached_now.took_over);
    attached.set_replayed_outputs_from(plan->replay_outputs_from);
    attached.set_replayed_events(replayed_events);
    SendToStream(std::move(response));
    if (plan->replay_outputs_from < next_sequence) {
      if (plan->mode == v1::OUTPUT_MODE_CHANGES) {
        for (v1::DetectorChanges& changes : ReplayChanges(plan->replay_outputs_from)) {
          v1::StreamResponse message;
          *message.mutable_changes() = std::move(changes);
          SendToStream(std::move(message));
        }
      } else {
        ReplayOutputs(plan->replay_outputs_from);
      }
    }
    for (const v1::AlarmEvent& event : events.held()) {
      if (event.id() <= received_event) continue;
      v1::StreamResponse message;
      *message.mutable_event() = event;
      SendToStream(std::move(message));
    }
    SendAck();
    return attached_now.id;
  }

  absl::StatusOr<uint64_t> AddWatcher(const v1::WatchRequest& request, WatchSink* watch_sink) {
    if (state != v1::SESSION_STATE_OPEN) return absl::FailedPreconditionError(ClosedMessage());
    if (!request.session_id().empty() && request.session_id() != def.session_id) {
      return absl::InvalidArgumentError(
          absl::StrCat("watch.session_id: '", request.session_id(), "' is not session ", def.session_id));
    }
    absl::StatusOr<uint64_t> id = watchers.Add(request, watch_sink);
    if (!id.ok()) return id.status();
    v1::WatchResponse first;
    *first.mutable_session() = Snapshot();
    watchers.Send(*id, std::move(first));
    if (request.history_s() > 0 && any_processed) SendHistory(*id, request.history_s());
    watchers.RemoveDropped();
    return *id;
  }

  void SendHistory(uint64_t watcher, double history_s) {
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
          def.limits.replay_buffer_samples));
      watchers.Send(watcher, std::move(notice));
    }
    if (begin == ring.size()) return;
    const int64_t first_sequence = ring.sequence(begin);
    ChangeTracker replay(def.detectors);
    SeedTracker(begin, &replay);
    v1::DetectorChanges changes;
    changes.set_first_sequence(first_sequence);
    changes.set_last_sequence(next_sequence - 1);
    for (int64_t i = begin; i < ring.size(); ++i) {
      watchers.AddSampleTo(watcher, ring.sequence(i), ring.t_ns(i), ring.outputs(i), ring.inputs(i));
      replay.Step(ring.sequence(i), ring.t_ns(i), ring.outputs(i), &changes);
    }
    watchers.SendCompleteTo(watcher, next_sequence);
    if (changes.changes_size() > 0) {
      v1::WatchResponse response;
      *response.mutable_changes() = std::move(changes);
      watchers.Send(watcher, std::move(response));
    }
    for (const v1::AlarmEvent& event : events.held()) {
      if (event.decided_sequence() < first_sequence) continue;
      v1::WatchResponse response;
      *response.mutable_event() = event;
      watchers.Send(watcher, std::move(response));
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
    (void)SyncAndRelease();  // the last batches' answers go before the close notice (none wait after)
    journal.reset();
    engine_events.clear();
    monitor->Finish(&engine_events);
    for (const AlarmEvent& e : engine_events) EmitEngineEvent(e, max_t_sequence, now);
    state = new_state == v1::SESSION_STATE_OPEN || new_state == v1::SESSION_STATE_UNSPECIFIED
                ? v1::SESSION_STATE_CLOSED
                : new_state;
    close_time = now;
    if (static_cast<int64_t>(reason.size()) > def.limits.max_string_length) {
      reason.resize(def.limits.max_string_length);
    }
    close_reason = std::move(reason);
    observer.OnClose(state);
    const std::string message = absl::StrCat("session ", def.session_id, " ", v1::SessionState_Name(state),
                                             close_reason.empty() ? "" : ": ", close_reason);
    watchers.CloseAll(Snapshot(), message);
    if (StreamSink* sink = stream.sink(); sink != nullptr) {
      v1::StreamResponse notice;
      notice.mutable_notice()->set_kind(v1::Notice::KIND_SESSION_CLOSED);
      notice.mutable_notice()->set_message(message);
      sink->Send(std::move(notice));
      stream.End(absl::OkStatus());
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
    watchers.SendToAll(watch);
    watchers.RemoveDropped();
  }

  size_t ApproximateBytes() const {
    size_t bytes = sizeof(State) + sizeof(Definition) + ring.ApproximateBytes() +
                   outputs.capacity() * sizeof(DetectorOutput) + engine_events.capacity() * sizeof(AlarmEvent) +
                   def.request.SpaceUsedLong();
    bytes += events.ApproximateBytes() + controls.size() * (sizeof(v1::ControlRecord) + 32);
    if (monitor) {
      // The detectors' windows (theta, reference, guard), a few doubles per sample each.
      for (const DetectorConfig& d : def.config.detectors) {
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

  const Definition& def;

  std::optional<RunMonitor> monitor;  // released at close
  ReplayBuffer ring;
  ChangeTracker tracker;  // the last processed sample's flags and states

  v1::SessionState state = v1::SESSION_STATE_OPEN;
  absl::Time close_time = absl::InfiniteFuture();
  absl::Time last_activity;
  absl::Time last_sample_time = absl::InfinitePast();
  std::string instance;  // the server instance holding the session (Snapshot)
  std::string close_reason;

  int64_t next_sequence = 0;
  v1::SessionCounts counts;
  bool any_processed = false;
  int64_t first_t_ns = 0;  // first and last processed sample
  int64_t last_t_ns = 0;
  int64_t max_t_ns = 0;  // the latest valid sample (the one RunMonitor last stepped)
  int64_t max_t_sequence = -1;

  EventLog events;
  std::vector<v1::ControlRecord> controls;  // arms and acknowledgements, for the export
  ArmingLog arming;
  StreamAttachment stream;
  WatcherSet watchers;
  BatchObserver observer;

  // A batch accepted (journaled) and partly stepped: ContinuePending steps the rest. Every other
  // input finishes it first (FinishPending), so the order of inputs is the journal's.
  PendingBatch pending;
  v1::SampleBatch sliced_batch;  // the batch StartBatch took (its storage reused)
  double pending_seconds = 0;    // the slices' processing time so far, for the observer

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
  // Group commit: the stream's answers about records not yet on disk (reply_gate.h).
  ReplyGate replies;
  absl::Status journal_failure;  // a failed sync: nothing more is told or accepted
};

// ---------------------------------------------------------------------------------------------

absl::StatusOr<std::unique_ptr<Session>> Session::Create(std::string session_id, std::string tenant,
                                                         const v1::CreateSessionRequest& request,
                                                         const SessionLimits& limits, absl::Time now) {
  absl::StatusOr<RunConfig> core = ValidateCreateRequest(request, limits);
  if (!core.ok()) return core.status();
  absl::StatusOr<RunMonitor> monitor = RunMonitor::Create(*core);
  if (!monitor.ok()) return monitor.status();
  std::vector<std::string> channel_names;
  for (const ChannelConfig& channel : core->channels) channel_names.push_back(channel.name);
  absl::StatusOr<protocol::BatchShape> shape = protocol::BatchShape::Create(std::move(channel_names), limits.max_batch_samples);
  if (!shape.ok()) return shape.status();
  auto definition = std::make_unique<const Definition>(session_id, tenant, limits, request, *std::move(core),
                                                       *std::move(shape), *monitor, now);
  return std::unique_ptr<Session>(new Session(std::move(definition), *std::move(monitor), now));
}

Session::Session(std::unique_ptr<const Definition> definition, RunMonitor monitor, absl::Time now)
    : session_id_(definition->session_id),
      tenant_(definition->tenant),
      definition_(std::move(definition)),
      state_(std::make_unique<State>(*definition_, std::move(monitor), now)),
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
  const v1::CreateSessionRequest& mine = definition_->request;
  return request.run_id() == mine.run_id() &&
         DeterministicBytes(request.record()) == DeterministicBytes(mine.record()) &&
         DeterministicBytes(request.config()) == DeterministicBytes(mine.config());
}

absl::StatusOr<uint64_t> Session::Attach(const v1::Attach& attach, StreamSink* sink, const Caller& caller,
                                         absl::Time now) {
  (void)caller;  // the reactor logs who attached; the session keeps no identity
  absl::MutexLock lock(&mu_);
  state_->FinishPending();
  return state_->Attach(attach, sink, now);
}

void Session::Detach(uint64_t attachment) {
  absl::MutexLock lock(&mu_);
  if (!state_->stream.Detach(attachment)) return;
  state_->replies.Clear();  // the next attach replays from the buffer what this stream was not told
}

namespace {

// Runs `work`, returning its wall time in seconds when `timed` (the observer wants it), else 0.
template <typename Work>
double Timed(bool timed, Work work) {
  if (!timed) {
    work();
    return 0;
  }
  const auto start = std::chrono::steady_clock::now();
  work();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

absl::Status Session::ProcessBatch(uint64_t attachment, const v1::SampleBatch& batch, absl::Time now) {
  absl::MutexLock lock(&mu_);
  State& s = *state_;
  if (absl::Status status = s.CheckAttachment(attachment); !status.ok()) return status;
  s.FinishPending();
  s.observer.Begin();
  s.observer.End(Timed(s.observer.active(), [&] { s.AcceptBatch(batch, now); }));
  return absl::OkStatus();
}

absl::StatusOr<bool> Session::StartBatch(uint64_t attachment, v1::SampleBatch batch, absl::Time now) {
  absl::MutexLock lock(&mu_);
  State& s = *state_;
  if (absl::Status status = s.CheckAttachment(attachment); !status.ok()) return status;
  s.FinishPending();
  s.sliced_batch.Swap(&batch);
  s.observer.Begin();
  const double seconds =
      Timed(s.observer.active(), [&] { s.AcceptBatch(s.sliced_batch, now, /*sliced=*/true); });
  if (s.has_pending()) {
    s.pending_seconds = seconds;
    return true;
  }
  s.observer.End(seconds);
  s.sliced_batch.Clear();
  return false;
}

bool Session::ContinueBatch() {
  absl::MutexLock lock(&mu_);
  State& s = *state_;
  if (!s.has_pending()) return false;
  bool more = false;
  s.pending_seconds += Timed(s.observer.active(), [&] { more = s.ContinuePending(); });
  if (!more) s.EndPending();
  return more;
}

bool Session::batch_pending() const {
  absl::MutexLock lock(&mu_);
  return state_->has_pending();
}

absl::Status Session::ApplyArm(uint64_t attachment, const v1::Arm& arm, const Caller& caller, absl::Time now) {
  (void)caller;
  absl::MutexLock lock(&mu_);
  if (absl::Status status = state_->CheckAttachment(attachment); !status.ok()) return status;
  state_->FinishPending();
  state_->AcceptArm(arm, now);
  return absl::OkStatus();
}

absl::Status Session::ApplyAcknowledge(uint64_t attachment, const v1::Acknowledge& ack, const Caller& caller,
                                       absl::Time now) {
  (void)caller;  // who (tenant, token label) is the reactor's log line; `by` is the record
  absl::MutexLock lock(&mu_);
  State& s = *state_;
  if (absl::Status status = s.CheckAttachment(attachment); !status.ok()) return status;
  s.FinishPending();
  s.last_activity = now;
  absl::StatusOr<v1::AlarmEvent> event = s.Acknowledge(ack, now);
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
  (void)caller;
  absl::MutexLock lock(&mu_);
  state_->FinishPending();
  absl::StatusOr<v1::AlarmEvent> event = state_->Acknowledge(ack, now);
  if (event.ok()) state_->SendEventToAll(*event);
  return event;
}

v1::RunSummary Session::Close(v1::SessionState state, std::string reason, absl::Time now) {
  absl::MutexLock lock(&mu_);
  state_->FinishPending();
  v1::RunSummary summary = state_->Close(state, std::move(reason), now);
  open_.store(false, std::memory_order_release);
  return summary;
}

absl::StatusOr<uint64_t> Session::AddWatcher(const v1::WatchRequest& request, WatchSink* sink, absl::Time now) {
  (void)now;  // watching is not activity: it does not keep an idle session open
  absl::MutexLock lock(&mu_);
  state_->FinishPending();
  return state_->AddWatcher(request, sink);
}

void Session::RemoveWatcher(uint64_t watcher) {
  absl::MutexLock lock(&mu_);
  state_->watchers.Remove(watcher);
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
  *bundle.mutable_effective_config() = state_->arming.EffectiveConfig(definition_->request.config());
  bundle.set_effective_config_sha256(Sha256Hex(DeterministicBytes(bundle.effective_config())));
  for (const v1::ControlRecord& record : state_->controls) *bundle.add_controls() = record;
  return bundle;
}

const std::string& Session::run_id() const { return definition_->request.run_id(); }

const std::string& Session::bench() const { return definition_->request.record().bench(); }

absl::Time Session::create_time() const { return definition_->create_time; }

v1::SessionState Session::state() const {
  absl::MutexLock lock(&mu_);
  return state_->state;
}

bool Session::open() const { return open_.load(std::memory_order_acquire); }

absl::Time Session::last_activity() const {
  absl::MutexLock lock(&mu_);
  return state_->last_activity;
}

absl::Time Session::close_time() const {
  absl::MutexLock lock(&mu_);
  return state_->close_time;
}

int Session::detector_count() const { return definition_->detectors; }

double Session::sample_rate_hz() const { return definition_->config.sample_rate_hz; }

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
  s.replies.Start(s.journal->appended());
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
          (void)s.Acknowledge(record.acknowledge(), at);
          break;
        case v1::SessionLogRecord::kClose: s.Close(record.close().state(), record.close().reason(), at); break;
        default:
          return absl::DataLossError(absl::StrCat("session log of ", create.session_id(), ": record ", i,
                                                  " holds no input (or one this build does not know)"));
      }
    }
    s.replaying = false;
    // Batches and arming come only from a stream: the next attach is a resume.
    for (const v1::SessionLogRecord& record : records) {
      if (record.has_batch() || record.has_arm()) s.stream.MarkHadStream();
    }
    if (s.state == v1::SESSION_STATE_OPEN) s.last_activity = now;  // idle time starts again
    session->open_.store(s.state == v1::SESSION_STATE_OPEN, std::memory_order_release);
  }
  return session;
}

void Session::SetObserver(std::unique_ptr<SessionObserver> observer) {
  absl::MutexLock lock(&mu_);
  state_->observer.Set(std::move(observer), definition_->config);
}

std::vector<std::string> Session::detector_kinds() const {
  std::vector<std::string> kinds;
  for (const v1::DetectorInfo& info : definition_->detector_infos) kinds.push_back(info.kind());
  return kinds;
}

Session::StreamActivity Session::Activity() const {
  absl::MutexLock lock(&mu_);
  const State& s = *state_;
  StreamActivity activity;
  activity.open = s.state == v1::SESSION_STATE_OPEN;
  activity.attached = s.stream.sink() != nullptr;
  activity.last_activity = s.last_activity;
  activity.samples_processed = s.counts.samples_processed();
  activity.first_t_ns = s.first_t_ns;
  activity.last_t_ns = s.last_t_ns;
  activity.declared_rate_hz = definition_->config.sample_rate_hz;
  return activity;
}

size_t Session::ApproximateBytes() const {
  absl::MutexLock lock(&mu_);
  return state_->ApproximateBytes();
}

}  // namespace hotfire::server
