// hotfire replay: streams a CSV recording to hotfired as a bench would, in real time (--speed 1),
// N times faster, or as fast as the server takes it (--speed 0).
//
// Creates (or finds again: idempotent on --run_id) the run's session with the JSON
// configuration, streams the recording in batches through a SampleStreamer (which reconnects
// and resumes by itself), prints alarm episodes as they arrive, closes the session (--close)
// and prints its summary. With --out_dir it writes outputs.csv and episodes.csv through the same
// writers as `hotfire detect`, so the files are byte for byte detect's on the same recording and
// configuration. Nothing partial is written when the run fails.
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
  RunConfig config_value;  // read from `config` by ReplayCommand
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


// One attempt at the run: a session created (or found again) for it, the recording streamed,
// the session closed. What it produced is in `out`; a failure's status has its message ready to
// print (what failed and why), its reason kept (client::IsSessionLost), and `exit_code` set.
struct Attempt {
  v1::Session session;
  std::optional<formats::OutputsCsvWriter> writer;  // written, not yet committed
  std::string outputs_path;
  std::string episodes_path;
  std::vector<v1::AlarmEvent> events;
  std::optional<v1::RunSummary> summary;
  client::StreamerStats stats;
};

// `status` described for the terminal (DescribeError), with its code and reason kept.
// The unary calls of a run (GetServerInfo, CreateSession, CloseSession) are idempotent: retried
// through a restart of the server or a cut connection, as the stream is, for up to --give_up_s.
client::BackoffOptions RetryBackoff(const ReplayFlags& flags) {
  client::BackoffOptions backoff;
  backoff.give_up_after = absl::Seconds(flags.give_up_s);
  return backoff;
}

client::RetryListener RetryLog(const ReplayFlags& flags, const std::string& what) {
  return [&flags, what](const absl::Status& status, absl::Duration delay) {
    if (!flags.quiet) {
      std::fprintf(stderr, "replay: %s: %s; trying again in %s\n", what.c_str(), status.ToString().c_str(),
                   absl::FormatDuration(delay).c_str());
    }
  };
}

template <typename T>
absl::StatusOr<T> Retried(const std::shared_ptr<grpc::Channel>& channel, const std::string& what,
                          const ReplayFlags& flags, const std::function<absl::StatusOr<T>()>& call) {
  return client::RetryIdempotent<T>(channel, RetryBackoff(flags), call, RetryLog(flags, what));
}

absl::Status Described(const ReplayFlags& flags, const absl::Status& status, const std::string& what, int* exit_code) {
  *exit_code = ExitCodeFor(status);
  return client::WithMessage(status, DescribeError(status, what, flags.connection.server));
}

absl::Status Local(const std::string& message, int code, int* exit_code) {
  *exit_code = code;
  return absl::InternalError(message);
}

absl::Status ReplayOnce(const ReplayFlags& flags, const std::shared_ptr<grpc::Channel>& channel,
                        client::ConnectionOptions connection, const std::string& run_id, const Recording& recording,
                        const client::RecordingBatcher& batcher, const v1::ServerInfo& info, Terminal* terminal,
                        Attempt* out, int* exit_code) {

  v1::RunRecord record;
  record.set_t0_ns(recording.time_ns[0]);
  record.set_bench(flags.bench);
  record.set_operator_name(flags.operator_name);
  record.set_description(absl::StrCat("replay of ", std::filesystem::path(flags.recording).filename().string()));
  const std::string creating = absl::StrCat("CreateSession for run '", run_id, "'");
  absl::StatusOr<v1::CreateSessionResponse> created = client::CreateRunSession(
      client::SessionClient(channel, connection), run_id, flags.config_value, record, RetryBackoff(flags),
      RetryLog(flags, creating));
  if (!created.ok()) return Described(flags, created.status(), creating, exit_code);
  out->session = created->session();
  const v1::Session& session = out->session;
  if (absl::Status fresh = client::CheckSessionIsFresh(session, run_id, "replay with another --run_id",
                                                       "a replay before this one");
      !fresh.ok()) {
    return Local(std::string(fresh.message()), kExitError, exit_code);
  }
  if (!flags.quiet) {
    std::fprintf(stderr, "session %s for run %s %s on %s, instance %s (%s)\n", session.session_id().c_str(),
                 run_id.c_str(), created->created() ? "created" : "found again", connection.target.c_str(),
                 session.instance().empty() ? "unnamed" : session.instance().c_str(), info.version().c_str());
  }
  // From now on every call of the run names the session's instance (the proxy's pin).
  connection.instance = session.instance();
  const client::SessionClient sessions(channel, connection);

  // outputs.csv needs every sample's outputs; its columns are the server's detectors.
  out->outputs_path = flags.out_dir.empty() ? "" : flags.out_dir + "/outputs.csv";
  out->episodes_path = flags.out_dir.empty() ? "" : flags.out_dir + "/episodes.csv";
  if (!flags.out_dir.empty() && flags.mode == v1::OUTPUT_MODE_EVERY_SAMPLE) {
    absl::StatusOr<formats::OutputsCsvWriter> opened = OpenOutputsWriter(session, out->outputs_path);
    if (!opened.ok()) return Local(std::string(opened.status().message()), kExitError, exit_code);
    out->writer.emplace(*std::move(opened));
  } else if (!flags.out_dir.empty() && !flags.quiet) {
    std::fprintf(stderr, "--mode changes: no per-sample outputs come back, so only %s is written\n",
                 out->episodes_path.c_str());
  }

  LiveRunHandler handler("replay", session.detectors_size(), out->writer ? &*out->writer : nullptr,
                         session.record().t0_ns(), terminal);
  // What is in flight when a stream breaks is what the server must re-send from its replay
  // buffer on resume: StreamerOptionsFor keeps it within half that buffer.
  const client::StreamerOptions options = client::StreamerOptionsFor(
      info, flags.mode, "hotfire-replay/0.1", flags.max_unacked_samples, absl::Seconds(flags.give_up_s));
  absl::StatusOr<std::unique_ptr<client::SampleStreamer>> streamer =
      client::SampleStreamer::Start(channel, connection, session.session_id(), &handler, options);
  if (!streamer.ok()) return Described(flags, streamer.status(), "StreamSamples", exit_code);

  client::SystemClock clock;
  absl::StatusOr<client::ReplayPacer> pacer = client::ReplayPacer::Create(flags.speed, recording.time_ns[0], &clock);
  if (!pacer.ok()) return Local(std::string(pacer.status().message()), kExitUsage, exit_code);
  const absl::Time start = absl::Now();
  const int64_t total = recording.size();
  absl::Status stream_status;
  int64_t sent = 0;
  for (int64_t b = 0; b < batcher.batch_count(); ++b) {
    pacer->WaitFor(batcher.last_time_ns(b));
    absl::StatusOr<int64_t> sequence = (*streamer)->Send(batcher.Batch(b));
    if (!sequence.ok()) {
      stream_status = sequence.status();
      break;
    }
    sent += batcher.size(b);
    terminal->Progress(sent, handler.processed_through() + 1, total, absl::ToDoubleSeconds(absl::Now() - start));
  }
  if (stream_status.ok()) stream_status = (*streamer)->Finish();
  (*streamer)->Stop();
  out->stats = (*streamer)->stats();
  const client::StreamerStats& stats = out->stats;
  terminal->Progress(sent, stats.processed_through + 1, total, absl::ToDoubleSeconds(absl::Now() - start));
  terminal->EndProgress();
  if (!stream_status.ok()) {
    return Described(flags, stream_status,
                     absl::StrCat("streaming run '", run_id, "' (", stats.processed_through + 1, " of ", total,
                                  " samples acknowledged; nothing written)"),
                     exit_code);
  }
  if (!handler.error().ok()) return Local(std::string(handler.error().message()), kExitError, exit_code);

  // The run's events: all of them from the summary when closing (closing ends open episodes),
  // else those the stream delivered.
  out->events = handler.events();
  if (flags.close) {
    absl::StatusOr<v1::RunSummary> closed =
        Retried<v1::RunSummary>(channel, absl::StrCat("CloseSession ", session.session_id()), flags,
                                [&] { return sessions.CloseSession(session.session_id(), "replay finished"); });
    if (!closed.ok()) return Described(flags, closed.status(), absl::StrCat("CloseSession ", session.session_id()), exit_code);
    const uint64_t seen = out->events.empty() ? 0 : out->events.back().id();
    for (const v1::AlarmEvent& e : closed->alarms()) {
      if (e.id() > seen && e.kind() != v1::AlarmEvent::KIND_ACKNOWLEDGED) {
        terminal->Line(terminal->events(), EventLine(e, session.record().t0_ns()));
      }
    }
    out->events.assign(closed->alarms().begin(), closed->alarms().end());
    out->summary = *std::move(closed);
  }
  return absl::OkStatus();
}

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
  flags->config_value = *config;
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
    std::error_code error;
    std::filesystem::create_directories(flags->out_dir, error);
    if (error) return Fail(absl::StrCat("cannot create --out_dir '", flags->out_dir, "': ", error.message()));
  }

  // One channel for the whole run, every attempt included: each call carries its own routing.
  absl::StatusOr<client::SessionClient> sessions = client::SessionClient::Connect(*connection);
  if (!sessions.ok()) return Fail(std::string(sessions.status().message()), kExitUsage);
  const absl::StatusOr<v1::ServerInfo> info =
      Retried<v1::ServerInfo>(sessions->channel(), absl::StrCat("GetServerInfo on ", connection->target), *flags,
                              [&] { return sessions->GetServerInfo(); });
  if (!info.ok()) return FailStatus(info.status(), absl::StrCat("GetServerInfo on ", connection->target), connection->target);
  const int32_t max_batch = info->limits().max_batch_samples();
  if (max_batch > 0 && flags->batch_samples > max_batch) {
    return Fail(absl::StrCat("--batch_samples: ", flags->batch_samples, " exceeds the server's limit of ", max_batch),
                kExitUsage);
  }

  // Behind a proxy routing by run (docs/scaling.md) every call of the run carries its id, so
  // that creating the session and streaming to it reach one instance; once the session exists,
  // its instance as well, so that the run stays there when the proxy's instances change.
  connection->run_id = run_id;
  const int max_restarts = flags->max_restarts;
  const bool json = flags->format == OutputFormat::kJson;
  Terminal terminal(flags->progress, json ? stderr : stdout);
  Attempt attempt;
  absl::Status failed;
  int exit_code = kExitError;
  int restarts = 0;
  for (;;) {
    connection->instance.clear();  // a new session: wherever the proxy routes the run now
    attempt = Attempt();
    failed = ReplayOnce(*flags, sessions->channel(), *connection, run_id, *recording, *batcher, *info, &terminal,
                        &attempt, &exit_code);
    if (failed.ok() || !client::IsSessionLost(failed) || restarts >= max_restarts) break;
    ++restarts;
    terminal.Line(stderr, absl::StrCat("replay: ", failed.message(), "; starting run '", run_id,
                                       "' again from its recording as a new session (restart ", restarts, " of at most ",
                                       max_restarts, "; its episodes are printed again)"));
  }
  if (!failed.ok()) {
    return Fail(restarts > 0 ? absl::StrCat(failed.message(), " (after ", restarts, " restarts, --max_restarts)")
                             : std::string(failed.message()),
                exit_code);
  }
  const v1::Session& session = attempt.session;
  std::optional<formats::OutputsCsvWriter>& writer = attempt.writer;
  const std::string& outputs_path = attempt.outputs_path;
  const std::string& episodes_path = attempt.episodes_path;
  const std::vector<v1::AlarmEvent>& events = attempt.events;
  const std::optional<v1::RunSummary>& summary = attempt.summary;
  const client::StreamerStats& stats = attempt.stats;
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
