// What `hotfire replay` and `hotfire stream` share around a run's live stream: the terminal that
// alarm lines and the progress bar share, the stream handler that writes every sample's outputs
// into detect's outputs.csv writer and prints alarm events as they arrive, and the run's files
// and counts at the end.
//
// Terminal is thread-safe (the stream's threads print through it). LiveRunHandler is called by
// one SampleStreamer (never two calls at once); its accessors are read after the stream ended,
// except processed_through(), which is atomic.
#ifndef HOTFIRE_CLIENTS_CLI_LIVE_RUN_H_
#define HOTFIRE_CLIENTS_CLI_LIVE_RUN_H_

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "hotfire/client/sample_streamer.h"
#include "hotfire/formats/episodes_csv.h"
#include "hotfire/formats/outputs_csv.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::cli {

// Progress bar and event lines share the terminal: an event line first wipes the bar.
class Terminal {
 public:
  // `events`: where alarm events are printed (stdout; stderr when stdout carries --format json).
  Terminal(bool progress, std::FILE* events) : progress_(progress), events_(events) {}

  std::FILE* events() const { return events_; }
  void Line(std::FILE* out, const std::string& text);
  void Progress(int64_t sent, int64_t acked, int64_t total, double elapsed_s);
  void EndProgress();

 private:
  void DrawLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const bool progress_;
  std::FILE* const events_;
  absl::Mutex mu_;
  bool bar_shown_ ABSL_GUARDED_BY(mu_) = false;
  absl::Time last_draw_ ABSL_GUARDED_BY(mu_) = absl::InfinitePast();
  int64_t sent_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t acked_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t total_ ABSL_GUARDED_BY(mu_) = 0;
  double elapsed_s_ ABSL_GUARDED_BY(mu_) = 0;
};

// What the stream delivers, for a live run: outputs into the CSV writer (when there is one),
// events printed (not acknowledgements) and kept. `command` prefixes its notes ("replay").
class LiveRunHandler final : public client::StreamHandler {
 public:
  LiveRunHandler(std::string command, int detectors, formats::OutputsCsvWriter* writer, int64_t t0_ns,
                 Terminal* terminal)
      : command_(std::move(command)), detectors_(detectors), writer_(writer), t0_ns_(t0_ns), terminal_(terminal) {}

  void OnAttached(const v1::Attached& attached) override;
  void OnOutputs(const v1::Outputs& outputs) override;
  void OnEvent(const v1::AlarmEvent& event) override;
  void OnAcknowledgement(const v1::Acknowledgement& ack) override { processed_through_ = ack.processed_through(); }
  void OnRejected(const v1::BatchRejected& r) override;
  void OnNotice(const v1::Notice& notice) override;
  void OnDisconnected(const absl::Status& why, absl::Duration retry_in) override;

  const std::vector<v1::AlarmEvent>& events() const { return events_; }
  const absl::Status& error() const { return error_; }
  int64_t rows() const { return rows_; }
  int64_t processed_through() const { return processed_through_.load(); }

 private:
  const std::string command_;
  const int detectors_;
  formats::OutputsCsvWriter* const writer_;
  const int64_t t0_ns_;
  Terminal* const terminal_;
  bool attached_once_ = false;
  std::vector<v1::AlarmEvent> events_;
  absl::Status error_;
  int64_t rows_ = 0;
  std::atomic<int64_t> processed_through_{-1};
};

// detect's outputs.csv writer at `path` with the session's detectors as its columns (not yet
// committed). The writer's error message as it is.
absl::StatusOr<formats::OutputsCsvWriter> OpenOutputsWriter(const v1::Session& session, const std::string& path);

// Commits outputs.csv (when `writer` has one) and writes episodes.csv (when `episodes_path` is
// not empty); the two go together: when episodes.csv fails, outputs.csv is removed.
absl::Status WriteRunFiles(std::optional<formats::OutputsCsvWriter>& writer, const std::string& outputs_path,
                           const std::string& episodes_path, const std::vector<formats::AlarmEpisode>& episodes);

// "stream: 1 attaches, 0 reconnects, 60 batches written (0 re-sent), 0 samples rejected".
void PrintStreamStats(std::FILE* out, const client::StreamerStats& stats);

// What --format json prints at the end of a live run: one document with the counts the text
// summary prints (episodes per detector, the stream's counts), the files written and the
// RunSummary itself. Pointers are not owned; `summary` null: the session was left open.
struct LiveRunReport {
  const v1::Session* session = nullptr;
  std::string run_id;
  const v1::RunSummary* summary = nullptr;
  client::StreamerStats stats;
  const std::vector<formats::AlarmEpisode>* episodes = nullptr;
  int restarts = 0;
  std::string outputs_file;   // empty: not written (null)
  std::string episodes_file;  // empty: not written (null)
};
std::string LiveRunJson(const LiveRunReport& report);

}  // namespace hotfire::cli

#endif  // HOTFIRE_CLIENTS_CLI_LIVE_RUN_H_
