#include "session_printing.h"

#include <algorithm>
#include <map>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/time.h"
#include "google/protobuf/util/json_util.h"
#include "hotfire/formats/json_writer.h"

namespace hotfire::cli {


std::string RelativeSeconds(int64_t t_ns, int64_t t0_ns) {
  return absl::StrFormat("%8.3f s", static_cast<double>(t_ns - t0_ns) * 1e-9);
}

std::string TimestampText(const google::protobuf::Timestamp& t) {
  if (t.seconds() == 0 && t.nanos() == 0) return "-";
  const absl::Time time = absl::FromUnixSeconds(t.seconds()) + absl::Nanoseconds(t.nanos());
  return absl::FormatTime("%Y-%m-%dT%H:%M:%E3SZ", time, absl::UTCTimeZone());
}


std::string EventLine(const v1::AlarmEvent& e, int64_t t0_ns) {
  const std::string who = absl::StrCat(e.detector_name(), " ", e.flag(), " (", client::DirectionName(e.direction()), ")");
  switch (e.kind()) {
    case v1::AlarmEvent::KIND_RAISED:
      return absl::StrCat("[", RelativeSeconds(e.start_ns(), t0_ns), "] RAISED   ", who, "  event ", e.id());
    case v1::AlarmEvent::KIND_CLEARED:
      return absl::StrCat("[", RelativeSeconds(e.end_ns(), t0_ns), "] CLEARED  ", who, "  episode ",
                          absl::StrFormat("%.3f-%.3f s", (e.start_ns() - t0_ns) * 1e-9, (e.end_ns() - t0_ns) * 1e-9),
                          "  event ", e.id());
    case v1::AlarmEvent::KIND_ACKNOWLEDGED:
      return absl::StrCat("[", RelativeSeconds(e.start_ns(), t0_ns), "] ACKED    ", who, "  by ", e.acknowledged_by(),
                          e.note().empty() ? "" : absl::StrCat(": ", e.note()), "  event ", e.episode_event_id());
    default:
      return absl::StrCat("[", RelativeSeconds(e.decided_ns(), t0_ns), "] event ", e.id(), " of kind ",
                          static_cast<int>(e.kind()));
  }
}

void PrintSessionTable(std::FILE* out, const std::vector<v1::Session>& sessions) {
  std::fprintf(out, "%-27s %-24s %-9s %10s %7s %5s %8s  %s\n", "SESSION", "RUN", "STATE", "SAMPLES", "ALARMS", "OPEN",
               "ATTACHED", "CREATED");
  for (const v1::Session& s : sessions) {
    std::fprintf(out, "%-27s %-24s %-9s %10lld %7lld %5d %8s  %s\n", s.session_id().c_str(), s.run_id().c_str(),
                 client::SessionStateName(s.state()).c_str(), static_cast<long long>(s.counts().samples_processed()),
                 static_cast<long long>(s.counts().alarms_raised()), s.open_alarms(), s.attached() ? "yes" : "no",
                 TimestampText(s.create_time()).c_str());
  }
  if (sessions.empty()) std::fprintf(out, "(no sessions)\n");
}

void PrintSessionBlock(std::FILE* out, const v1::Session& s) {
  const v1::SessionCounts& c = s.counts();
  std::fprintf(out, "session     %s\n", s.session_id().c_str());
  std::fprintf(out, "run         %s\n", s.run_id().c_str());
  std::fprintf(out, "tenant      %s\n", s.tenant().c_str());
  if (!s.instance().empty()) std::fprintf(out, "instance    %s\n", s.instance().c_str());
  std::fprintf(out, "state       %s%s\n", client::SessionStateName(s.state()).c_str(),
               s.attached() ? " (a stream is attached)" : (s.archived() ? " (from the run archive)" : ""));
  std::fprintf(out, "created     %s\n", TimestampText(s.create_time()).c_str());
  if (s.has_close_time()) std::fprintf(out, "closed      %s\n", TimestampText(s.close_time()).c_str());
  if (!s.record().bench().empty()) std::fprintf(out, "bench       %s\n", s.record().bench().c_str());
  if (!s.record().operator_name().empty()) std::fprintf(out, "operator    %s\n", s.record().operator_name().c_str());
  std::fprintf(out, "samples     %lld processed, %lld rejected, %lld duplicates skipped; next sequence %lld\n",
               static_cast<long long>(c.samples_processed()), static_cast<long long>(c.samples_rejected()),
               static_cast<long long>(c.duplicate_samples()), static_cast<long long>(s.next_sequence()));
  std::fprintf(out, "alarms      %lld raised, %d open, %lld acknowledged\n", static_cast<long long>(c.alarms_raised()),
               s.open_alarms(), static_cast<long long>(c.alarms_acknowledged()));
  std::fprintf(out, "streams     %lld attaches, %lld take-overs; %d watchers\n", static_cast<long long>(c.attaches()),
               static_cast<long long>(c.takeovers()), s.watchers());
  std::fprintf(out, "config      sha256 %s\n", s.config_sha256().c_str());
  for (int d = 0; d < s.detectors_size(); ++d) {
    const v1::DetectorInfo& info = s.detectors(d);
    std::fprintf(out, "detector %d  %s (%s): s1 %s, s2 %s, residual in %s; flags are evidence of %s\n", d,
                 info.name().c_str(), info.kind().c_str(), info.s1_flag().c_str(), info.s2_flag().c_str(),
                 info.residual_unit().c_str(),
                 info.evidence() == "fault_state" ? "a fault's state (up while it lasts)" : "changes (edges) only");
  }
}

std::string MessageJson(const google::protobuf::Message& message) {
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = true;
  options.preserve_proto_field_names = true;
  std::string json;
  if (!google::protobuf::util::MessageToJsonString(message, &json, options).ok()) return "{}\n";
  return json;
}

void PrintSummary(std::FILE* out, const v1::RunSummary& summary) {
  const v1::Session& s = summary.session();
  const v1::SessionCounts& c = s.counts();
  const int64_t t0 = s.record().t0_ns();
  std::fprintf(out, "session %s (run %s): %s%s%s\n", s.session_id().c_str(), s.run_id().c_str(),
               client::SessionStateName(s.state()).c_str(), summary.close_reason().empty() ? "" : ", ",
               summary.close_reason().c_str());
  std::fprintf(out, "samples: %lld processed in %lld batches, %lld rejected (%lld batches), %lld duplicates skipped\n",
               static_cast<long long>(c.samples_processed()), static_cast<long long>(c.batches_processed()),
               static_cast<long long>(c.samples_rejected()), static_cast<long long>(c.batches_rejected()),
               static_cast<long long>(c.duplicate_samples()));
  if (c.samples_processed() > 0) {
    std::fprintf(out, "time: %s to %s after T0\n", RelativeSeconds(summary.first_t_ns(), t0).c_str(),
                 RelativeSeconds(summary.last_t_ns(), t0).c_str());
  }
  std::fprintf(out, "alarms: %lld raised, %lld acknowledged\n", static_cast<long long>(c.alarms_raised()),
               static_cast<long long>(c.alarms_acknowledged()));
  // Episodes per detector, from the CLEARED events.
  std::map<std::string, int> episodes;
  for (const v1::DetectorInfo& d : s.detectors()) episodes[d.name()] = 0;
  for (const v1::AlarmEvent& e : summary.alarms()) {
    if (e.kind() == v1::AlarmEvent::KIND_CLEARED) ++episodes[e.detector_name()];
  }
  if (!s.detectors().empty()) {
    std::fprintf(out, "%-28s %9s\n", "detector", "episodes");
    for (const v1::DetectorInfo& d : s.detectors()) std::fprintf(out, "%-28s %9d\n", d.name().c_str(), episodes[d.name()]);
  }
}

}  // namespace hotfire::cli
