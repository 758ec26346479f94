#include "hotfire/dashboard/watch_json.h"

#include <cmath>
#include <optional>

#include "absl/time/time.h"
#include "hotfire/client/state_names.h"
#include "hotfire/formats/run_config_proto.h"
#include "hotfire/run_channels.h"

namespace hotfire::dashboard {

using formats::JsonWriter;
namespace {

bool HasTime(const google::protobuf::Timestamp& t) { return t.seconds() != 0 || t.nanos() != 0; }

std::string Rfc3339(const google::protobuf::Timestamp& t) {
  const absl::Time time = absl::FromUnixSeconds(t.seconds()) + absl::Nanoseconds(t.nanos());
  return absl::FormatTime("%Y-%m-%dT%H:%M:%E3SZ", time, absl::UTCTimeZone());
}

void WriteTime(JsonWriter& json, const char* key, const google::protobuf::Timestamp& t) {
  json.Key(key);
  if (HasTime(t)) {
    json.String(Rfc3339(t));
  } else {
    json.Null();
  }
}

void WriteEnvelope(JsonWriter& json, const char* key, const google::protobuf::RepeatedField<double>& values) {
  json.Key(key).BeginArray();
  for (double v : values) json.Double(v, 7);
  json.EndArray();
}



std::string NoticeKindText(v1::WatchNotice::Kind k) {
  switch (k) {
    case v1::WatchNotice::KIND_DECIMATED:
      return "decimated";
    case v1::WatchNotice::KIND_DROPPED:
      return "dropped";
    case v1::WatchNotice::KIND_SESSION_CLOSED:
      return "session_closed";
    case v1::WatchNotice::KIND_DRAINING:
      return "draining";
    case v1::WatchNotice::KIND_HISTORY_TRUNCATED:
      return "history_truncated";
    default:
      return "unknown";
  }
}

void WriteOutputs(const v1::DecimatedOutputs& o, int64_t t0, JsonWriter& json) {
  json.BeginObject().Key("first_sequence").Int(o.first_sequence());
  json.Key("t_start").BeginArray();
  for (int64_t t : o.t_start_ns()) json.Double(RelativeSeconds(t, t0));
  json.EndArray().Key("t_end").BeginArray();
  for (int64_t t : o.t_end_ns()) json.Double(RelativeSeconds(t, t0));
  json.EndArray().Key("samples").BeginArray();
  for (int32_t n : o.samples()) json.Int(n);
  json.EndArray().Key("detectors").BeginArray();
  for (const v1::DecimatedDetector& d : o.detectors()) {
    json.BeginObject();
    WriteEnvelope(json, "residual_min", d.residual().min());
    WriteEnvelope(json, "residual_max", d.residual().max());
    WriteEnvelope(json, "delta", d.delta().max());
    WriteEnvelope(json, "s1", d.s1().max());
    WriteEnvelope(json, "s2", d.s2().max());
    json.Key("flags").BeginArray();
    for (uint32_t f : d.flags()) json.Uint(f);
    json.EndArray().Key("state").BeginArray();
    for (int s : d.state()) json.String(client::DetectorStateName(s));
    json.EndArray().EndObject();
  }
  json.EndArray().Key("inputs").BeginArray();
  for (const v1::Envelope& e : o.inputs()) {
    json.BeginObject();
    WriteEnvelope(json, "min", e.min());
    WriteEnvelope(json, "max", e.max());
    json.EndObject();
  }
  json.EndArray().EndObject();
}

void WriteChanges(const v1::DetectorChanges& c, int64_t t0, JsonWriter& json) {
  json.BeginObject().Key("first_sequence").Int(c.first_sequence()).Key("last_sequence").Int(c.last_sequence());
  json.Key("changes").BeginArray();
  for (const v1::DetectorChange& change : c.changes()) {
    json.BeginObject()
        .Key("sequence")
        .Int(change.sequence())
        .Key("t")
        .Double(RelativeSeconds(change.t_ns(), t0))
        .Key("detector")
        .Int(change.detector())
        .Key("flags")
        .Uint(change.flags())
        .Key("state")
        .String(client::DetectorStateName(change.state()))
        .EndObject();
  }
  json.EndArray().EndObject();
}

void WriteAlarm(const v1::AlarmEvent& e, int64_t t0, JsonWriter& json) {
  json.BeginObject()
      .Key("id")
      .Uint(e.id())
      .Key("kind")
      .String(client::EventKindName(e.kind()))
      .Key("detector")
      .Int(e.detector())
      .Key("detector_name")
      .String(e.detector_name())
      .Key("direction")
      .String(client::DirectionName(e.direction()))
      .Key("flag")
      .String(e.flag())
      .Key("start")
      .Double(RelativeSeconds(e.start_ns(), t0))
      .Key("end")
      .Double(RelativeSeconds(e.end_ns(), t0))
      .Key("decided")
      .Double(RelativeSeconds(e.decided_ns(), t0))
      .Key("episode_event_id")
      .Uint(e.episode_event_id())
      .Key("acknowledged_by")
      .String(e.acknowledged_by())
      .Key("note")
      .String(e.note());
  WriteTime(json, "time", e.time());
  json.EndObject();
}

// The run's channels with their conversion to SI, exactly as the engine converts them (units,
// gauge pressures made absolute); nullopt if the configuration does not convert (hotfired
// accepted it, so only a configuration of a newer hotfired could fail here).
std::optional<RunChannels> ChannelsOf(const v1::RunConfig& config) {
  absl::StatusOr<RunConfig> core = formats::RunConfigFromProto(config);
  if (!core.ok()) return std::nullopt;
  absl::StatusOr<RunChannels> channels = RunChannels::Create(*core);
  if (!channels.ok()) return std::nullopt;
  return *std::move(channels);
}

void WriteLimit(JsonWriter& json, const char* key, bool has, double value) {
  json.Key(key);
  if (has) {
    json.Double(value, 15);  // a configured limit as written (3.64, not 3.6400000000000001)
  } else {
    json.Null();
  }
}

// "limits" of a redline: its channel, the limits as configured (in the channel's unit, what the
// input charts plot) and in SI (the unit of the redline's residual, the channel's value).
void WriteRedlineLimits(const v1::Redline& redline, const std::optional<RunChannels>& channels, JsonWriter& json) {
  int index = -1;
  if (channels) {
    for (int c = 0; c < channels->size(); ++c) {
      if (channels->channel(c).name == redline.channel()) index = c;
    }
  }
  const UnitConversion* unit = index >= 0 ? &channels->conversion(index) : nullptr;
  json.Key("limits").BeginObject().Key("channel").String(redline.channel());
  WriteLimit(json, "low", redline.has_low(), redline.low());
  WriteLimit(json, "high", redline.has_high(), redline.high());
  WriteLimit(json, "low_si", redline.has_low() && unit != nullptr, unit ? unit->ToSi(redline.low()) : 0);
  WriteLimit(json, "high_si", redline.has_high() && unit != nullptr, unit ? unit->ToSi(redline.high()) : 0);
  json.EndObject();
}

}  // namespace

double RelativeSeconds(int64_t t_ns, int64_t t0_ns) {
  // Whole seconds and the remainder separately: the difference of two epoch times fits int64 but
  // its conversion to double must not round the nanoseconds away for short runs.
  const int64_t d = t_ns - t0_ns;
  return static_cast<double>(d / 1'000'000'000) + static_cast<double>(d % 1'000'000'000) / 1e9;
}

void WriteSessionJson(const v1::Session& s, int backend, bool details, JsonWriter& json) {
  json.BeginObject()
      .Key("backend")
      .Int(backend)
      .Key("session_id")
      .String(s.session_id())
      .Key("run_id")
      .String(s.run_id())
      .Key("tenant")
      .String(s.tenant())
      .Key("state")
      .String(client::SessionStateName(s.state()))
      .Key("archived")
      .Bool(s.archived())
      .Key("bench")
      .String(s.record().bench())
      .Key("operator_name")
      .String(s.record().operator_name())
      .Key("description")
      .String(s.record().description());
  WriteTime(json, "t0_utc", s.record().t0_utc());
  json.Key("t0_utc_ms");
  if (HasTime(s.record().t0_utc())) {
    json.Double(static_cast<double>(s.record().t0_utc().seconds()) * 1e3 + s.record().t0_utc().nanos() / 1e6, 15);
  } else {
    json.Null();
  }
  WriteTime(json, "create_time", s.create_time());
  WriteTime(json, "close_time", s.close_time());
  WriteTime(json, "last_sample_time", s.last_sample_time());
  json.Key("attached")
      .Bool(s.attached())
      .Key("watchers")
      .Int(s.watchers())
      .Key("samples_processed")
      .Int(s.counts().samples_processed())
      .Key("alarms_raised")
      .Int(s.counts().alarms_raised())
      .Key("alarms_acknowledged")
      .Int(s.counts().alarms_acknowledged())
      .Key("open_alarms")
      .Int(s.open_alarms())
      .Key("detector_count")
      .Int(s.detectors_size());
  if (details) {
    json.Key("sample_rate_hz").Double(s.config().has_sample_rate_hz() ? s.config().sample_rate_hz() : 1000.0);
    json.Key("channels").BeginArray();
    for (const v1::Channel& c : s.config().channels()) {
      json.BeginObject().Key("name").String(c.name()).Key("unit").String(c.unit()).EndObject();
    }
    json.EndArray().Key("detectors").BeginArray();
    bool any_redline = false;
    for (const v1::Detector& d : s.config().detectors()) any_redline = any_redline || d.has_redline();
    const std::optional<RunChannels> channels = any_redline ? ChannelsOf(s.config()) : std::nullopt;
    for (int i = 0; i < s.detectors_size(); ++i) {
      const v1::DetectorInfo& d = s.detectors(i);
      // Redlines and groups decide by their own rule: no CUSUM, no threshold factor.
      const bool redline = d.kind() == "redline" || d.kind() == "group";
      json.BeginObject()
          .Key("name")
          .String(d.name())
          .Key("kind")
          .String(d.kind())
          .Key("s1_flag")
          .String(d.s1_flag())
          .Key("s2_flag")
          .String(d.s2_flag())
          .Key("residual_unit")
          .String(d.residual_unit())
          .Key("evidence")
          .String(d.evidence())
          .Key("s1_meaning")
          .String(d.s1_meaning())
          .Key("s2_meaning")
          .String(d.s2_meaning());
      json.Key("threshold_factor");
      if (d.has_threshold_factor()) {
        json.Double(d.threshold_factor());  // the server's: the configured one or the one from a false-alarm target
      } else if (redline) {
        json.Null();  // a redline or a group decides by its own rule: no CUSUM
      } else {
        const bool configured = i < s.config().detectors_size() && s.config().detectors(i).has_cusum() &&
                                s.config().detectors(i).cusum().has_threshold_factor();
        json.Double(configured ? s.config().detectors(i).cusum().threshold_factor() : 2.0);  // proto default
      }
      if (i < s.config().detectors_size() && s.config().detectors(i).has_redline()) {
        WriteRedlineLimits(s.config().detectors(i).redline(), channels, json);
      }
      json.EndObject();
    }
    json.EndArray();
  }
  json.EndObject();
}

std::string WatchEventType(const v1::WatchResponse& r) {
  switch (r.message_case()) {
    case v1::WatchResponse::kSession:
      return "session";
    case v1::WatchResponse::kOutputs:
      return "outputs";
    case v1::WatchResponse::kChanges:
      return "changes";
    case v1::WatchResponse::kEvent:
      return "alarm";
    case v1::WatchResponse::kNotice:
      return "notice";
    default:
      return "";
  }
}

std::string WatchResponseJson(const v1::WatchResponse& r, int backend, int64_t t0_ns) {
  JsonWriter json;
  switch (r.message_case()) {
    case v1::WatchResponse::kSession:
      WriteSessionJson(r.session(), backend, /*details=*/true, json);
      break;
    case v1::WatchResponse::kOutputs:
      WriteOutputs(r.outputs(), t0_ns, json);
      break;
    case v1::WatchResponse::kChanges:
      WriteChanges(r.changes(), t0_ns, json);
      break;
    case v1::WatchResponse::kEvent:
      WriteAlarm(r.event(), t0_ns, json);
      break;
    case v1::WatchResponse::kNotice:
      json.BeginObject()
          .Key("kind")
          .String(NoticeKindText(r.notice().kind()))
          .Key("message")
          .String(r.notice().message())
          .Key("rate")
          .Double(r.notice().rate())
          .EndObject();
      break;
    default:
      json.BeginObject().EndObject();
  }
  return json.str();
}

}  // namespace hotfire::dashboard
