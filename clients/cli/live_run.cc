#include "live_run.h"

#include <algorithm>
#include <cstdio>
#include <span>
#include <string>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "hotfire/formats/json_writer.h"
#include "hotfire/formats/outputs_proto.h"
#include "session_printing.h"

namespace hotfire::cli {

void Terminal::Line(std::FILE* out, const std::string& text) {
  absl::MutexLock lock(&mu_);
  if (bar_shown_) std::fputs("\r\033[K", stderr);
  std::fprintf(out, "%s\n", text.c_str());
  std::fflush(out);
  if (bar_shown_) DrawLocked();
}

void Terminal::Progress(int64_t sent, int64_t acked, int64_t total, double elapsed_s) {
  if (!progress_) return;
  absl::MutexLock lock(&mu_);
  const absl::Time now = absl::Now();
  if (bar_shown_ && now - last_draw_ < absl::Milliseconds(100) && sent < total) return;
  last_draw_ = now;
  sent_ = sent;
  acked_ = acked;
  total_ = total;
  elapsed_s_ = elapsed_s;
  DrawLocked();
  bar_shown_ = true;
}

void Terminal::EndProgress() {
  absl::MutexLock lock(&mu_);
  if (bar_shown_) std::fputs("\n", stderr);
  bar_shown_ = false;
}

void Terminal::DrawLocked() {
  constexpr int kWidth = 30;
  const double fraction = total_ > 0 ? static_cast<double>(acked_) / static_cast<double>(total_) : 1.0;
  const int filled = static_cast<int>(fraction * kWidth);
  std::string bar(filled, '#');
  bar.resize(kWidth, '.');
  std::fprintf(stderr, "\r[%s] %3d%%  %lld/%lld samples acknowledged, %lld sent  %.1f s", bar.c_str(),
               static_cast<int>(100 * fraction), static_cast<long long>(acked_), static_cast<long long>(total_),
               static_cast<long long>(sent_), elapsed_s_);
  std::fflush(stderr);
}

void LiveRunHandler::OnAttached(const v1::Attached& attached) {
  if (attached_once_) {
    terminal_->Line(stderr, absl::StrCat(command_, ": stream resumed at sequence ", attached.next_sequence(),
                                         "; the server re-sends outputs from ", attached.replayed_outputs_from(),
                                         " and ", attached.replayed_events(), " events"));
  }
  attached_once_ = true;
}

void LiveRunHandler::OnOutputs(const v1::Outputs& outputs) {
  if (writer_ == nullptr || !error_.ok()) return;
  absl::StatusOr<std::vector<DetectorOutput>> rows = formats::OutputsFromProto(outputs, detectors_);
  if (!rows.ok()) {
    error_ = absl::InternalError(absl::StrCat("outputs from sequence ", outputs.first_sequence(), ": ",
                                              rows.status().message()));
    return;
  }
  const std::span<const DetectorOutput> all(*rows);
  for (int i = 0; i < outputs.t_ns_size(); ++i) {
    writer_->Append(outputs.t_ns(i), all.subspan(static_cast<size_t>(i) * detectors_, detectors_));
  }
  rows_ += outputs.t_ns_size();
}

void LiveRunHandler::OnEvent(const v1::AlarmEvent& event) {
  events_.push_back(event);
  if (event.kind() != v1::AlarmEvent::KIND_ACKNOWLEDGED) terminal_->Line(terminal_->events(), EventLine(event, t0_ns_));
}

void LiveRunHandler::OnRejected(const v1::BatchRejected& r) {
  terminal_->Line(stderr, absl::StrCat(command_, ": the server rejected the batch at sequence ", r.first_sequence(),
                                       " (", r.samples(), " samples, ", v1::BatchRejected::Reason_Name(r.reason()),
                                       "): ", r.message(), r.consumed() ? "; its samples are lost" : ""));
}

void LiveRunHandler::OnNotice(const v1::Notice& notice) {
  terminal_->Line(stderr, absl::StrCat(command_, ": server notice ", v1::Notice::Kind_Name(notice.kind()), ": ",
                                       notice.message()));
}

void LiveRunHandler::OnDisconnected(const absl::Status& why, absl::Duration retry_in) {
  terminal_->Line(stderr, absl::StrCat(command_, ": the stream broke (", absl::StatusCodeToString(why.code()), ": ",
                                       why.message(), "); reconnecting in ", absl::FormatDuration(retry_in)));
}

absl::StatusOr<formats::OutputsCsvWriter> OpenOutputsWriter(const v1::Session& session, const std::string& path) {
  formats::OutputColumnsSpec spec;
  for (const v1::DetectorInfo& d : session.detectors()) {
    spec.detector_names.push_back(d.name());
    spec.flag_names.emplace_back(d.s1_flag(), d.s2_flag());
  }
  return formats::OutputsCsvWriter::Open(path, spec);
}

absl::Status WriteRunFiles(std::optional<formats::OutputsCsvWriter>& writer, const std::string& outputs_path,
                           const std::string& episodes_path, const std::vector<formats::AlarmEpisode>& episodes) {
  if (writer) {
    if (absl::Status s = writer->Commit(); !s.ok()) return s;
  }
  if (!episodes_path.empty()) {
    if (absl::Status s = formats::WriteEpisodesCsv(episodes, episodes_path); !s.ok()) {
      if (writer) std::remove(outputs_path.c_str());  // the two files go together
      return s;
    }
  }
  return absl::OkStatus();
}

void PrintStreamStats(std::FILE* out, const client::StreamerStats& stats) {
  std::fprintf(out, "stream: %lld attaches, %lld reconnects, %lld batches written (%lld re-sent), %lld samples rejected\n",
               static_cast<long long>(stats.attaches), static_cast<long long>(stats.reconnects),
               static_cast<long long>(stats.batches_written), static_cast<long long>(stats.batches_resent),
               static_cast<long long>(stats.samples_rejected));
}

std::string LiveRunJson(const LiveRunReport& r) {
  const v1::Session& session = *r.session;
  const std::vector<formats::AlarmEpisode>& episodes = *r.episodes;
  const client::StreamerStats& stats = r.stats;
  std::string out = absl::StrCat("{\"session_id\": ", formats::JsonQuote(session.session_id()), ", \"run_id\": ",
                                 formats::JsonQuote(r.run_id), ", \"closed\": ", r.summary ? "true" : "false",
                                 ", \"samples_acknowledged\": ", stats.processed_through + 1, ",\n \"detectors\": [");
  for (int d = 0; d < session.detectors_size(); ++d) {
    const std::string& name = session.detectors(d).name();
    const auto count = std::count_if(episodes.begin(), episodes.end(),
                                     [&name](const formats::AlarmEpisode& e) { return e.detector == name; });
    absl::StrAppend(&out, d == 0 ? "" : ", ", "{\"detector\": ", formats::JsonQuote(name), ", \"episodes\": ", count, "}");
  }
  absl::StrAppend(&out, "],\n \"episodes\": ", episodes.size(), ", \"restarts\": ", r.restarts,
                  ",\n \"stream\": {\"attaches\": ", stats.attaches, ", \"reconnects\": ", stats.reconnects,
                  ", \"batches_written\": ", stats.batches_written, ", \"batches_resent\": ", stats.batches_resent,
                  ", \"samples_rejected\": ", stats.samples_rejected, "},\n \"outputs_file\": ",
                  r.outputs_file.empty() ? "null" : formats::JsonQuote(r.outputs_file), ", \"episodes_file\": ",
                  r.episodes_file.empty() ? "null" : formats::JsonQuote(r.episodes_file), ",\n \"summary\": ",
                  r.summary ? MessageJson(*r.summary) : "null", "}\n");
  return out;
}

}  // namespace hotfire::cli
