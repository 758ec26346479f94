// hotfire replay: streams a CSV recording to hotfired as a bench would, in real time (--speed 1),
// N times faster, or as fast as the server takes it (--speed 0).
//
// The run itself is client::ReplayRun (hotfire/client/replay_run.h): it creates (or finds again:
// idempotent on --run_id) the run's session with the JSON configuration, streams the recording
// in batches through a SampleStreamer (which reconnects and resumes by itself), closes the
// session (--close), and starts the run again as a new session when its session is lost. This
// file is its command line and its terminal: the alarm episodes printed as they arrive, the
// summary, and with --out_dir outputs.csv and episodes.csv through the same writers as `hotfire
// detect`, so the files are byte for byte detect's on the same recording and configuration.
// Nothing partial is written when the run fails.
#include <unistd.h>

#include <atomic>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "client_flags.h"
#include "command_line.h"
#include "commands.h"
#include "recording_input.h"
#include "hotfire/client/connection.h"
#include "hotfire/client/episodes_from_events.h"
#include "hotfire/client/recording_batcher.h"
#include "hotfire/client/replay_pacer.h"
#include "hotfire/client/replay_run.h"
#include "hotfire/client/sample_streamer.h"
#include "hotfire/client/retry.h"
#include "hotfire/client/run_session.h"
#include "hotfire/client/session_client.h"
#include "hotfire/formats/episodes_csv.h"
#include "hotfire/formats/outputs_csv.h"
#include "hotfire/formats/outputs_proto.h"
#include "hotfire/formats/plausibility.h"
#include "hotfire/formats/recording_csv.h"
#include "hotfire/formats/run_config_json.h"
#include "hotfire/formats/run_config_proto.h"
#include "hotfire/formats/json_writer.h"
#include "live_run.h"
#include "session_printing.h"

namespace hotfire::cli {
namespace {

constexpr char kCommand[] = "hotfire replay";

struct ReplayFlags {
  // As given on the command line.
  std::string recording;
  std::string config;
  std::string out_dir;
  std::string run_id;
  double speed = 1;
  int64_t batch_samples = 50;
  std::string mode_name = "every_sample";
  std::string progress_name = "auto";
  bool close = true;
  bool quiet = false;
  std::string timezone;
  std::string bench;
  std::string operator_name;
  int64_t max_unacked_samples = 20'000;
  double give_up_s = 300;
  int32_t max_restarts = 3;
  OutputFormat format = OutputFormat::kText;
  ConnectionFlags connection;
  // Derived by CheckFlags / ReplayCommand.
  v1::OutputMode mode = v1::OUTPUT_MODE_EVERY_SAMPLE;
  bool progress = false;
};

void AddFlags(CLI::App& app, ReplayFlags* f) {
  app.add_option("--recording", f->recording, "CSV recording to stream: a time_ns column, then one column per channel");
  AddTimezoneFlag(app, &f->timezone);
  app.add_option("--config", f->config, "JSON run configuration of the session (docs/configuration.md)");
  app.add_option("--out_dir", f->out_dir, "write outputs.csv and episodes.csv here, byte for byte detect's");
  app.add_option("--run_id", f->run_id,
                 "the run's id, the session's idempotency key (default: the configuration's run_id, else the "
                 "recording's file name without extension)");
  app.add_option("--speed", f->speed,
                 "1: real time from the recording's timestamps; N: N times faster; 0: as fast as the server takes it");
  app.add_option("--batch_samples", f->batch_samples, "samples per batch");
  app.add_option("--mode", f->mode_name,
                 "what the server sends back: every_sample (every sample's outputs: needed for outputs.csv) or "
                 "changes (flag changes, events and acknowledgements only)");
  app.add_option("--progress", f->progress_name,
                 "progress bar on stderr: auto (when stderr is a terminal), always, never");
  app.add_flag("--close", f->close,
               "close the session at the end (its open episodes end) and print the run's summary; --close=false "
               "leaves it open");
  app.add_flag("--quiet", f->quiet, "print nothing on stderr but errors");
  app.add_option("--bench", f->bench, "RunRecord.bench, e.g. mascotte");
  app.add_option("--operator_name", f->operator_name, "RunRecord's operator: who runs the test");
  app.add_option("--max_unacked_samples", f->max_unacked_samples,
                 "samples sent and not yet acknowledged before replay waits (at most half the server's replay buffer)");
  app.add_option("--give_up_s", f->give_up_s, "stop reconnecting after the stream has been down this long, s");
  app.add_option("--max_restarts", f->max_restarts,
                 "times the run starts again from the recording as a new session when its session is lost with its "
                 "server instance (behind a proxy spreading runs over instances, docs/scaling.md); 0: never");
  AddFormatFlag(app, &f->format);
  AddConnectionFlags(app, &f->connection, /*with_instance=*/false);
}

// The values checked and the derived ones set: INVALID_ARGUMENT naming the flag (a usage error).
absl::Status CheckFlags(ReplayFlags& f) {
  if (f.recording.empty() || f.config.empty()) return absl::InvalidArgumentError("--recording and --config are required");
  if (!(f.speed >= 0) || f.speed > 1e9) {
    return absl::InvalidArgumentError(absl::StrCat("--speed: must be >= 0 (0: as fast as possible), got ", f.speed));
  }
  if (f.batch_samples < 1) return absl::InvalidArgumentError(absl::StrCat("--batch_samples: must be >= 1, got ", f.batch_samples));
  if (f.mode_name == "every_sample") {
    f.mode = v1::OUTPUT_MODE_EVERY_SAMPLE;
  } else if (f.mode_name == "changes") {
    f.mode = v1::OUTPUT_MODE_CHANGES;
  } else {
    return absl::InvalidArgumentError(absl::StrCat("--mode: every_sample or changes, got '", f.mode_name, "'"));
  }
  if (f.progress_name == "auto") {
    f.progress = !f.quiet && ::isatty(STDERR_FILENO) == 1;
  } else if (f.progress_name == "always") {
    f.progress = true;
  } else if (f.progress_name == "never") {
    f.progress = false;
  } else {
    return absl::InvalidArgumentError(absl::StrCat("--progress: auto, always or never, got '", f.progress_name, "'"));
  }
  if (f.max_restarts < 0 || f.max_restarts > 100) {
    return absl::InvalidArgumentError(absl::StrCat("--max_restarts: must be in [0, 100], got ", f.max_restarts));
  }
  if (f.max_unacked_samples < 1) {
    return absl::InvalidArgumentError(absl::StrCat("--max_unacked_samples: must be >= 1, got ", f.max_unacked_samples));
  }
  if (!(f.give_up_s >= 0)) return absl::InvalidArgumentError(absl::StrCat("--give_up_s: must be >= 0, got ", f.give_up_s));
  return absl::OkStatus();
}

int Fail(const std::string& message, int code = kExitError) {
  std::fprintf(stderr, "%s: %s\n", kCommand, message.c_str());
  return code;
}

int FailStatus(const absl::Status& status, const std::string& what, const std::string& server) {
  return Fail(DescribeError(status, what, server), ExitCodeFor(status));
}


// The replay's side of each attempt of client::ReplayRun: the session's first line, the
// outputs.csv writer and the handler of its stream (new ones per attempt: a restarted run's
// files are its new session's), retries and restarts said on stderr, the progress bar.
class ReplayTerminalListener final : public client::ReplayListener {
 public:
  ReplayTerminalListener(const ReplayFlags& flags, const std::string& run_id, const client::ConnectionOptions& connection,
                         const v1::ServerInfo& info, Terminal* terminal)
      : flags_(flags), run_id_(run_id), connection_(connection), info_(info), terminal_(terminal) {
    outputs_path_ = flags.out_dir.empty() ? "" : flags.out_dir + "/outputs.csv";
    episodes_path_ = flags.out_dir.empty() ? "" : flags.out_dir + "/episodes.csv";
  }

  absl::StatusOr<client::StreamHandler*> OnSession(const v1::CreateSessionResponse& created, int) override {
    const v1::Session& session = created.session();
    if (!flags_.quiet) {
      std::fprintf(stderr, "session %s for run %s %s on %s, instance %s (%s)\n", session.session_id().c_str(),
                   run_id_.c_str(), created.created() ? "created" : "found again", connection_.target.c_str(),
                   session.instance().empty() ? "unnamed" : session.instance().c_str(), info_.version().c_str());
    }
    // outputs.csv needs every sample's outputs; its columns are the server's detectors.
    handler_.reset();
    writer_.reset();
    if (!flags_.out_dir.empty() && flags_.mode == v1::OUTPUT_MODE_EVERY_SAMPLE) {
      absl::StatusOr<formats::OutputsCsvWriter> opened = OpenOutputsWriter(session, outputs_path_);
      if (!opened.ok()) return absl::InternalError(opened.status().message());
      writer_.emplace(*std::move(opened));
    } else if (!flags_.out_dir.empty() && !flags_.quiet) {
      std::fprintf(stderr, "--mode changes: no per-sample outputs come back, so only %s is written\n",
                   episodes_path_.c_str());
    }
    handler_ = std::make_unique<LiveRunHandler>("replay", session.detectors_size(), writer_ ? &*writer_ : nullptr,
                                                session.record().t0_ns(), terminal_);
    return handler_.get();
  }

  void OnRetry(const std::string& what, const absl::Status& status, absl::Duration delay) override {
    if (!flags_.quiet) {
      std::fprintf(stderr, "replay: %s: %s; trying again in %s\n", what.c_str(), status.ToString().c_str(),
                   absl::FormatDuration(delay).c_str());
    }
  }

  void OnProgress(int64_t sent, int64_t acknowledged, int64_t total, absl::Duration elapsed) override {
    sent_ = sent;
    total_ = total;
    elapsed_ = elapsed;
    terminal_->Progress(sent, acknowledged, total, absl::ToDoubleSeconds(elapsed));
  }

  absl::Status OnStreamEnded(const absl::Status&, const client::StreamerStats& stats) override {
    terminal_->Progress(sent_, stats.processed_through + 1, total_, absl::ToDoubleSeconds(elapsed_));
    terminal_->EndProgress();
    return handler_ ? handler_->error() : absl::OkStatus();
  }

  void OnRestart(const absl::Status& lost, const std::string& call, int restart, int max_restarts) override {
    terminal_->Line(stderr, absl::StrCat("replay: ", DescribeError(lost, call, flags_.connection.server),
                                         "; starting run '", run_id_,
                                         "' again from its recording as a new session (restart ", restart,
                                         " of at most ", max_restarts, "; its episodes are printed again)"));
  }

  std::optional<formats::OutputsCsvWriter>& writer() { return writer_; }
  const std::string& outputs_path() const { return outputs_path_; }
  const std::string& episodes_path() const { return episodes_path_; }
  const LiveRunHandler* handler() const { return handler_.get(); }

 private:
  const ReplayFlags& flags_;
  const std::string& run_id_;
  const client::ConnectionOptions& connection_;
  const v1::ServerInfo& info_;
  Terminal* const terminal_;
  std::string outputs_path_;
  std::string episodes_path_;
  std::optional<formats::OutputsCsvWriter> writer_;  // written, not yet committed
  std::unique_ptr<LiveRunHandler> handler_;
  int64_t sent_ = 0;
  int64_t total_ = 0;
  absl::Duration elapsed_;
};

}  // namespace

int ReplayCommand(const std::vector<std::string>& args) {
  std::unique_ptr<CLI::App> app = NewCommandApp(
      "hotfire replay",
      "Streams a CSV recording to hotfired as a bench would (real time, N times faster or flat out), prints alarm "
      "episodes as they arrive, closes the session and prints its summary; --out_dir writes detect's files.");
  auto flags = std::make_unique<ReplayFlags>();
  AddFlags(*app, flags.get());
  if (std::optional<int> done = ParseCommandLine(*app, args)) return *done;
  if (std::optional<int> missing = RequireFlags(*app, {"--recording", "--config"})) return *missing;
  if (absl::Status s = CheckFlags(*flags); !s.ok()) return UsageError(*app, s.message());
  absl::StatusOr<client::ConnectionOptions> connection = ConnectionOptionsFromFlags(flags->connection);
  if (!connection.ok()) {
    return Fail(std::string(connection.status().message()),
                connection.status().code() == absl::StatusCode::kInvalidArgument ? kExitUsage : kExitError);
  }

  // Everything local first: a bad file is reported before anything is created on the server.
  absl::StatusOr<RunConfig> config = formats::ReadRunConfigJson(flags->config);
  if (!config.ok()) return Fail(std::string(config.status().message()));
  if (!flags->quiet) std::fprintf(stderr, "reading %s\n", flags->recording.c_str());
  absl::StatusOr<Recording> recording = ReadWholeRecordingFile(flags->recording, flags->timezone);
  if (!recording.ok()) return Fail(std::string(recording.status().message()));
  if (recording->size() == 0) return Fail(absl::StrCat(flags->recording, ": no samples"));
  for (const std::string& line : formats::PlausibilityLines(formats::CheckPlausibility(*config, *recording))) {
    std::fprintf(stderr, "warning: %s: %s\n", flags->recording.c_str(), line.c_str());  // advisory: the run goes on
  }
  absl::StatusOr<client::RecordingBatcher> batcher =
      client::RecordingBatcher::Create(*recording, *config, flags->batch_samples);
  if (!batcher.ok()) return Fail(absl::StrCat(flags->recording, ": ", batcher.status().message()));
  std::string run_id = flags->run_id;
  if (run_id.empty()) run_id = config->run_id;
  if (run_id.empty()) run_id = std::filesystem::path(flags->recording).stem().string();
  if (!flags->out_dir.empty()) {
    if (absl::Status created = CreateOutputDirectory(flags->out_dir); !created.ok()) {
      return Fail(std::string(created.message()));
    }
  }

  // One channel for the whole run, every attempt included: each call carries its own routing.
  absl::StatusOr<client::SessionClient> sessions = client::SessionClient::Connect(*connection);
  if (!sessions.ok()) return Fail(std::string(sessions.status().message()), kExitUsage);
  // The unary calls of a run (GetServerInfo, CreateSession, CloseSession) are idempotent: retried
  // through a restart of the server or a cut connection, as the stream is, for up to --give_up_s.
  client::BackoffOptions retry;
  retry.give_up_after = absl::Seconds(flags->give_up_s);
  const std::string asking = absl::StrCat("GetServerInfo on ", connection->target);
  const absl::StatusOr<v1::ServerInfo> info = client::RetryIdempotent<v1::ServerInfo>(
      sessions->channel(), retry, [&] { return sessions->GetServerInfo(); },
      [&](const absl::Status& status, absl::Duration delay) {
        if (!flags->quiet) {
          std::fprintf(stderr, "replay: %s: %s; trying again in %s\n", asking.c_str(), status.ToString().c_str(),
                       absl::FormatDuration(delay).c_str());
        }
      });
  if (!info.ok()) return FailStatus(info.status(), asking, connection->target);
  const int32_t max_batch = info->limits().max_batch_samples();
  if (max_batch > 0 && flags->batch_samples > max_batch) {
    return Fail(absl::StrCat("--batch_samples: ", flags->batch_samples, " exceeds the server's limit of ", max_batch),
                kExitUsage);
  }

  client::ReplayRunOptions options;
  options.run_id = run_id;
  options.config = *config;
  options.record.set_t0_ns(recording->time_ns[0]);
  options.record.set_bench(flags->bench);
  options.record.set_operator_name(flags->operator_name);
  options.record.set_description(
      absl::StrCat("replay of ", std::filesystem::path(flags->recording).filename().string()));
  options.speed = flags->speed;
  options.mode = flags->mode;
  options.max_unacked_samples = flags->max_unacked_samples;
  options.give_up_after = absl::Seconds(flags->give_up_s);
  options.close = flags->close;
  options.max_restarts = flags->max_restarts;
  absl::StatusOr<client::ReplayRun> replay = client::ReplayRun::Create(*sessions, &*batcher, std::move(options));
  if (!replay.ok()) return Fail(std::string(replay.status().message()), kExitUsage);

  const bool json = flags->format == OutputFormat::kJson;
  Terminal terminal(flags->progress, json ? stderr : stdout);
  ReplayTerminalListener listener(*flags, run_id, *connection, *info, &terminal);
  const client::ReplayResult result = replay->Run(*info, &listener);
  const int restarts = result.restarts;
  if (!result.status.ok()) {
    const std::string message = result.call.empty()
                                    ? std::string(result.status.message())
                                    : DescribeError(result.status, result.call, flags->connection.server);
    const int exit_code = result.call.empty() ? kExitError : ExitCodeFor(result.status);
    return Fail(restarts > 0 ? absl::StrCat(message, " (after ", restarts, " restarts, --max_restarts)") : message,
                exit_code);
  }
  const v1::Session& session = result.session;
  std::optional<formats::OutputsCsvWriter>& writer = listener.writer();
  const std::string& outputs_path = listener.outputs_path();
  const std::string& episodes_path = listener.episodes_path();
  // The run's events: all of them from the summary when closing (closing ends open episodes),
  // else those the stream delivered.
  const std::vector<v1::AlarmEvent> events =
      result.summary ? std::vector<v1::AlarmEvent>(result.summary->alarms().begin(), result.summary->alarms().end())
                     : listener.handler()->events();
  const std::optional<v1::RunSummary>& summary = result.summary;
  const client::StreamerStats& stats = result.stats;
  const std::vector<formats::AlarmEpisode> episodes = client::EpisodesFromEvents(events);
  if (absl::Status s = WriteRunFiles(writer, outputs_path, episodes_path, episodes); !s.ok()) {
    return Fail(std::string(s.message()));
  }

  if (json) {
    LiveRunReport report{&session, run_id, summary ? &*summary : nullptr, stats, &episodes, restarts,
                         writer ? outputs_path : "", episodes_path};
    const std::string out = LiveRunJson(report);
    std::fputs(out.c_str(), stdout);
    return kExitOk;
  }
  if (summary) {
    PrintSummary(stdout, *summary);
  } else {
    std::printf("session %s (run %s) left open (--close=false): %lld samples acknowledged\n",
                session.session_id().c_str(), run_id.c_str(), static_cast<long long>(stats.processed_through + 1));
  }
  PrintStreamStats(stdout, stats);
  if (restarts > 0) {
    std::printf("run restarted %d time%s from the recording: its session was lost with its server instance\n",
                restarts, restarts == 1 ? "" : "s");
  }
  if (writer) {
    std::printf("wrote %s and %s (%zu episodes)\n", outputs_path.c_str(), episodes_path.c_str(), episodes.size());
  } else if (!episodes_path.empty()) {
    std::printf("wrote %s (%zu episodes)\n", episodes_path.c_str(), episodes.size());
  }
  if (!flags->close && !episodes_path.empty()) {
    std::printf("(episodes still open at the end are not in %s until the session is closed)\n", episodes_path.c_str());
  }
  return kExitOk;
}

}  // namespace hotfire::cli
