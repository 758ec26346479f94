// hotfire stream: a bench's live path with no C++ or Python of its own. A DAQ program pipes its
// samples, in detect's CSV format (header first), into `hotfire stream`, which parses them as
// they arrive (formats::CsvRecordingParser), streams them into the run's session (created with
// the configuration, idempotent on --run_id, as replay does), prints alarm episodes as they
// arrive, and at the end of the input closes the session and prints its summary; --out_dir
// writes outputs.csv and episodes.csv as `hotfire detect` would on the same samples.
//
// Batching (ParsedInput): parsed rows are sent once --batch_samples of them are ready, or once
// the oldest of them has waited --max_delay_ms (stdin is polled with that deadline), so at any
// rate a sample reaches the detectors within about max_delay_ms of its line.
//
// How it ends (docs/cli.md):
//   end of input: the last line is parsed, everything is sent, the session closed; exit 0.
//   SIGINT/SIGTERM: the samples read in whole lines are sent (a line without its newline yet is
//     dropped), the session closed, the files written; exit 130/143. Closed rather than left
//     open: the input is gone, a session left open would only hold its episodes open until the
//     server expires it, and `stream` never appends to a session that already holds samples.
//   --keep_run: the run survives its server (client::KeptRun): every sample since T0 is kept
//     (--keep_run_max_mb) and, when the session is lost or its server stays unreachable for
//     --keep_run_move_after_s, the run is re-created on the next of --keep_run_servers and sent
//     again whole; alarms already printed are not printed again, acknowledgements are made again.
//   a malformed line: the error names its line and column; the rows before it are sent and the
//     session is closed with the error as its reason (the server holds those samples: `hotfire
//     sessions export`); --out_dir is not written (detect writes nothing for such a file); exit 1.
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "client_flags.h"
#include "command_line.h"
#include "commands.h"
#include "hotfire/client/connection.h"
#include "hotfire/client/episodes_from_events.h"
#include "hotfire/client/kept_run.h"
#include "hotfire/client/retry.h"
#include "hotfire/client/run_session.h"
#include "hotfire/client/sample_streamer.h"
#include "hotfire/client/session_client.h"
#include "hotfire/formats/csv_recording_parser.h"
#include "hotfire/formats/plausibility.h"
#include "hotfire/formats/recording_reader.h"
#include "hotfire/formats/run_config_json.h"
#include "input_pump.h"
#include "live_run.h"
#include "parsed_input.h"
#include "session_printing.h"

namespace hotfire::cli {
namespace {

constexpr char kCommand[] = "hotfire stream";
constexpr char kSource[] = "stdin";

// The signal that asked to stop (SIGINT, SIGTERM), 0 while none. Set by the handler; the input
// loop sees it within one poll (which the signal interrupts, or max_delay_ms at most).
std::atomic<int> stop_signal{0};
extern "C" void OnStopSignal(int signo) { stop_signal.store(signo); }

void InstallStopHandlers() {
  struct sigaction action {};
  action.sa_handler = OnStopSignal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = 0;  // no SA_RESTART: poll returns at once
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

struct StreamFlags {
  std::string config;
  std::string run_id;
  std::string out_dir;
  int64_t batch_samples = 50;
  int64_t max_delay_ms = 20;
  bool quiet = false;
  std::string bench;
  std::string operator_name;
  std::string timezone;
  int64_t max_unacked_samples = 20'000;
  double give_up_s = 300;
  // Keep the run (client::KeptRun): every sample since T0 held, the run moved to another server
  // when its session is lost.
  bool keep_run = false;
  double keep_run_max_mb = 256;
  std::string keep_run_servers;  // comma-separated
  double keep_run_move_after_s = 30;
  int32_t keep_run_max_moves = 10;
  OutputFormat format = OutputFormat::kText;
  ConnectionFlags connection;
};

void AddFlags(CLI::App& app, StreamFlags* f) {
  app.add_option("--config", f->config, "JSON run configuration of the session (docs/configuration.md)");
  app.add_option("--run_id", f->run_id, "the run's id, the session's idempotency key");
  app.add_option("--out_dir", f->out_dir,
                 "at the end, write outputs.csv and episodes.csv here, byte for byte detect's on the same samples");
  app.add_option("--batch_samples", f->batch_samples, "send once this many rows are parsed");
  app.add_option("--max_delay_ms", f->max_delay_ms,
                 "send what is parsed once its oldest row has waited this long, ms: alarms stay live at slow rates");
  app.add_flag("--quiet", f->quiet, "print nothing on stderr but errors and warnings");
  app.add_option("--bench", f->bench, "RunRecord.bench, e.g. mascotte");
  app.add_option("--operator_name", f->operator_name, "RunRecord's operator: who runs the test");
  app.add_option("--timezone", f->timezone,
                 "IANA zone of datetime times without a UTC offset (default: UTC, with a warning)");
  app.add_option("--max_unacked_samples", f->max_unacked_samples,
                 "samples sent and not yet acknowledged before reading stdin waits");
  app.add_option("--give_up_s", f->give_up_s, "stop reconnecting after the stream has been down this long, s");
  app.add_flag("--keep_run", f->keep_run,
               "keep every sample since T0 and, when the run's session is lost with its server instance, re-create "
               "the run on the next server (--keep_run_servers, else --server again behind a proxy), send it all "
               "again and go on: alarms already printed are not printed again, acknowledgements are made again");
  app.add_option("--keep_run_max_mb", f->keep_run_max_mb,
                 "with --keep_run: the most the kept samples may take, MiB (8 bytes a time and a value); past it "
                 "the run stops with an error rather than dropping any");
  app.add_option("--keep_run_servers", f->keep_run_servers,
                 "with --keep_run: other hotfired to move the run to, host:port,host:port, tried in order after --server");
  app.add_option("--keep_run_move_after_s", f->keep_run_move_after_s,
                 "with --keep_run: a stream down this long means its server is not coming back: the run moves, s");
  app.add_option("--keep_run_max_moves", f->keep_run_max_moves, "with --keep_run: the most times the run moves");
  AddFormatFlag(app, &f->format);
  AddConnectionFlags(app, &f->connection, /*with_instance=*/false);
}

absl::Status CheckFlags(const StreamFlags& f) {
  if (f.batch_samples < 1 || f.batch_samples > 1'000'000) {
    return absl::InvalidArgumentError(absl::StrCat("--batch_samples: must be in [1, 1000000], got ", f.batch_samples));
  }
  if (f.max_delay_ms < 1 || f.max_delay_ms > 10'000) {
    return absl::InvalidArgumentError(absl::StrCat("--max_delay_ms: must be in [1, 10000], got ", f.max_delay_ms));
  }
  if (f.max_unacked_samples < 1) {
    return absl::InvalidArgumentError(absl::StrCat("--max_unacked_samples: must be >= 1, got ", f.max_unacked_samples));
  }
  if (!(f.give_up_s >= 0)) return absl::InvalidArgumentError(absl::StrCat("--give_up_s: must be >= 0, got ", f.give_up_s));
  if (!(f.keep_run_max_mb > 0) || f.keep_run_max_mb > 1'048'576) {
    return absl::InvalidArgumentError(
        absl::StrCat("--keep_run_max_mb: must be in (0, 1048576], got ", f.keep_run_max_mb));
  }
  if (!(f.keep_run_move_after_s > 0) || f.keep_run_move_after_s > 86'400) {
    return absl::InvalidArgumentError(
        absl::StrCat("--keep_run_move_after_s: must be in (0, 86400], got ", f.keep_run_move_after_s));
  }
  if (f.keep_run_max_moves < 0 || f.keep_run_max_moves > 100) {
    return absl::InvalidArgumentError(
        absl::StrCat("--keep_run_max_moves: must be in [0, 100], got ", f.keep_run_max_moves));
  }
  for (absl::string_view server : absl::StrSplit(f.keep_run_servers, ',', absl::SkipWhitespace())) {
    if (absl::StrContains(server, ' ')) {
      return absl::InvalidArgumentError(absl::StrCat("--keep_run_servers: '", server, "' is not a host:port"));
    }
  }
  const bool keep_flags = f.keep_run_max_mb != 256 || !f.keep_run_servers.empty() || f.keep_run_move_after_s != 30 ||
                          f.keep_run_max_moves != 10;
  if (keep_flags && !f.keep_run) {
    return absl::InvalidArgumentError("--keep_run_max_mb, --keep_run_servers, --keep_run_move_after_s and "
                                      "--keep_run_max_moves need --keep_run");
  }
  return absl::OkStatus();
}

// A failure's message and exit code, printed once by StreamCommand.
struct Failure {
  std::string message;
  int code = kExitError;
};

// Why the input ended.
enum class InputEnd { kEnd, kSignal, kBadInput };

// One run of `hotfire stream`: the server's limits, stdin up to the first sample, the session,
// the input loop, the close. Each step either goes on or returns the Failure to print.
class StreamRun {
 public:
  StreamRun(const StreamFlags& flags, RunConfig config, client::ConnectionOptions connection)
      : flags_(flags), config_(std::move(config)), connection_(std::move(connection)) {}

  std::optional<Failure> Connect();
  // Reads stdin until the first sample (the run's T0) has been parsed.
  std::optional<Failure> ReadHead(ParsedInput& input);
  std::optional<Failure> OpenSession();
  void PumpInput(ParsedInput& input);
  // Finishes the stream, closes the session, prints the summary, writes the files.
  std::optional<Failure> Close();

 private:
  client::BackoffOptions Retry() const {
    client::BackoffOptions backoff;
    backoff.give_up_after = absl::Seconds(flags_.give_up_s);
    return backoff;
  }
  client::RetryListener RetryLog(const std::string& what) const {
    return [this, what](const absl::Status& status, absl::Duration delay) {
      if (!flags_.quiet) {
        std::fprintf(stderr, "stream: %s: %s; trying again in %s\n", what.c_str(), status.ToString().c_str(),
                     absl::FormatDuration(delay).c_str());
      }
    };
  }
  Failure FromStatus(const absl::Status& status, const std::string& what) const {
    return {DescribeError(status, what, connection_.target), ExitCodeFor(status)};
  }
  void Send(const std::vector<v1::SampleBatch>& batches);
  void OnMoved(const client::RunMove& move);
  void SendParsed(ParsedInput& input);
  void Warn(ParsedInput& input) const {
    for (const std::string& w : input.TakeWarnings()) std::fprintf(stderr, "warning: %s: %s\n", kSource, w.c_str());
  }

  const StreamFlags& flags_;
  const RunConfig config_;
  client::ConnectionOptions connection_;
  std::optional<client::SessionClient> sessions_;
  v1::ServerInfo info_;
  std::vector<v1::SampleBatch> first_;  // what ReadHead parsed, sent once the session is open
  v1::Session session_;
  std::string outputs_path_, episodes_path_;
  std::optional<formats::OutputsCsvWriter> writer_;
  const bool json_ = flags_.format == OutputFormat::kJson;
  // Alarm lines on stdout; on stderr when stdout carries the --format json document.
  Terminal terminal_{/*progress=*/false, json_ ? stderr : stdout};
  std::unique_ptr<LiveRunHandler> handler_;
  std::unique_ptr<client::KeptRun> run_;
  absl::Status stream_status_;  // the first Send that failed
  int64_t sent_ = 0;
  bool input_open_ = true;  // stdin neither ended nor stopped by a bad line
  InputEnd end_ = InputEnd::kEnd;
  std::string input_error_;
};

std::optional<Failure> StreamRun::Connect() {
  connection_.run_id = flags_.run_id;  // routing by run behind a proxy (docs/scaling.md)
  absl::StatusOr<client::SessionClient> sessions = client::SessionClient::Connect(connection_);
  if (!sessions.ok()) return Failure{std::string(sessions.status().message()), kExitUsage};
  sessions_.emplace(*std::move(sessions));
  const std::string call = absl::StrCat("GetServerInfo on ", connection_.target);
  absl::StatusOr<v1::ServerInfo> info = client::RetryIdempotent<v1::ServerInfo>(
      sessions_->channel(), Retry(), [&] { return sessions_->GetServerInfo(); }, RetryLog(call));
  if (!info.ok()) return FromStatus(info.status(), call);
  info_ = *std::move(info);
  if (const int32_t max = info_.limits().max_batch_samples(); max > 0 && flags_.batch_samples > max) {
    return Failure{absl::StrCat("--batch_samples: ", flags_.batch_samples, " exceeds the server's limit of ", max),
                   kExitUsage};
  }
  return std::nullopt;
}

std::optional<Failure> StreamRun::ReadHead(ParsedInput& input) {
  InputPump pump(STDIN_FILENO);
  std::string chunk, error;
  for (;;) {
    if (const int signo = stop_signal.load(); signo != 0) {
      return Failure{absl::StrCat("stopped by ", strsignal(signo), " before the first sample; no session was created"),
                     128 + signo};
    }
    const InputPump::Event e = pump.Next(absl::InfiniteDuration(), &chunk, &error);
    if (e == InputPump::Event::kError) return Failure{absl::StrCat("reading stdin: ", error, "; no session was created")};
    if (e == InputPump::Event::kQuiet) continue;
    const absl::Status parsed =
        e == InputPump::Event::kEnd ? input.Finish(absl::Now()) : input.Feed(chunk, absl::Now());
    Warn(input);
    if (input.parser().header_read() && (input.pending() > 0 || !parsed.ok())) {
      // The header names the channels: a configured one missing is the first thing to say.
      Recording rows;
      absl::StatusOr<std::vector<v1::SampleBatch>> batches = input.TakeBatches(&rows);
      if (!batches.ok()) {
        return Failure{absl::StrCat(kSource, ": ", batches.status().message(), "; no session was created")};
      }
      first_ = *std::move(batches);
      // Channels whose first samples do not look like their declared unit, as detect and replay
      // warn for a whole file ("is it in Pa?"): advisory, the run goes on.
      for (const std::string& line : formats::PlausibilityLines(formats::CheckPlausibility(config_, rows))) {
        std::fprintf(stderr, "warning: %s (first %lld samples): %s\n", kSource, static_cast<long long>(rows.size()),
                     line.c_str());
      }
    }
    if (!first_.empty()) {
      if (!parsed.ok()) {  // a bad line right after the first rows: still a run, ended at once
        end_ = InputEnd::kBadInput;
        input_error_ = std::string(parsed.message());
      }
      input_open_ = parsed.ok() && e != InputPump::Event::kEnd;
      return std::nullopt;
    }
    // Nothing to stream: a bad header, a header and no sample ("no samples"), an empty stdin.
    if (!parsed.ok()) return Failure{absl::StrCat(parsed.message(), "; no session was created")};
  }
}

std::optional<Failure> StreamRun::OpenSession() {
  v1::RunRecord record;
  record.set_t0_ns(first_.front().t_ns(0));  // the first sample's time is the run's T0
  record.set_bench(flags_.bench);
  record.set_operator_name(flags_.operator_name);
  record.set_description("streamed from stdin by hotfire stream");
  const std::string creating = absl::StrCat("CreateSession for run '", flags_.run_id, "'");
  absl::StatusOr<v1::CreateSessionResponse> created =
      client::CreateRunSession(*sessions_, flags_.run_id, config_, record, Retry(), RetryLog(creating));
  if (!created.ok()) return FromStatus(created.status(), creating);
  session_ = created->session();
  if (absl::Status fresh = client::CheckSessionIsFresh(session_, flags_.run_id, "stream with another --run_id",
                                                       "an earlier stream of this run");
      !fresh.ok()) {
    return Failure{std::string(fresh.message())};
  }
  if (!flags_.quiet) {
    std::fprintf(stderr, "session %s for run %s %s on %s, instance %s (%s)\n", session_.session_id().c_str(),
                 flags_.run_id.c_str(), created->created() ? "created" : "found again", connection_.target.c_str(),
                 session_.instance().empty() ? "unnamed" : session_.instance().c_str(), info_.version().c_str());
  }
  connection_.instance = session_.instance();  // the proxy's pin from now on

  if (!flags_.out_dir.empty()) {
    outputs_path_ = flags_.out_dir + "/outputs.csv";
    episodes_path_ = flags_.out_dir + "/episodes.csv";
    absl::StatusOr<formats::OutputsCsvWriter> opened = OpenOutputsWriter(session_, outputs_path_);
    if (!opened.ok()) return Failure{std::string(opened.status().message())};
    writer_.emplace(*std::move(opened));
  }
  handler_ = std::make_unique<LiveRunHandler>("stream", session_.detectors_size(), writer_ ? &*writer_ : nullptr,
                                              session_.record().t0_ns(), &terminal_);
  const client::StreamerOptions options =
      client::StreamerOptionsFor(info_, v1::OUTPUT_MODE_EVERY_SAMPLE, "hotfire-stream/0.1", flags_.max_unacked_samples,
                                 absl::Seconds(flags_.give_up_s));
  client::KeptRunSpec spec;
  spec.connection = connection_;
  spec.run_id = flags_.run_id;
  spec.config = config_;
  spec.record = record;
  spec.streamer = options;
  spec.retry = Retry();
  spec.keep.enabled = flags_.keep_run;
  spec.keep.max_bytes = static_cast<int64_t>(flags_.keep_run_max_mb * (1 << 20));
  for (absl::string_view server : absl::StrSplit(flags_.keep_run_servers, ',', absl::SkipWhitespace())) {
    spec.keep.other_targets.emplace_back(absl::StripAsciiWhitespace(server));
  }
  spec.keep.move_after = absl::Seconds(flags_.keep_run_move_after_s);
  spec.keep.max_moves = flags_.keep_run_max_moves;
  absl::StatusOr<std::unique_ptr<client::KeptRun>> run = client::KeptRun::Start(
      std::move(spec), sessions_->channel(), session_, handler_.get(),
      [this](const client::RunMove& move) { OnMoved(move); });
  if (!run.ok()) return FromStatus(run.status(), "StreamSamples");
  run_ = *std::move(run);
  if (flags_.keep_run && !flags_.quiet) {
    std::fprintf(stderr, "keeping the run: every sample since T0 held (at most %g MiB), moved to %s if its session "
                 "is lost\n", flags_.keep_run_max_mb,
                 flags_.keep_run_servers.empty() ? "--server again" : flags_.keep_run_servers.c_str());
  }
  Send(first_);
  return std::nullopt;
}

void StreamRun::Send(const std::vector<v1::SampleBatch>& batches) {
  for (const v1::SampleBatch& batch : batches) {
    if (!stream_status_.ok()) return;
    absl::StatusOr<int64_t> sequence = run_->Send(batch);  // blocks under backpressure, and while the run moves
    if (!sequence.ok() && run_->refused_at_keep_limit()) {
      // The keep limit (KeptRun refused the batch before sending it). The firing is watched on:
      // the run goes on unkept, and the operator is told it can no longer move.
      terminal_.Line(stderr, absl::StrFormat("stream: the samples kept since T0 reached --keep_run_max_mb (%g MiB, %d "
                                             "samples sent): keeping the run stops here; it goes on streaming to "
                                             "session %s, but can no longer move to another server if that session "
                                             "is lost",
                                             flags_.keep_run_max_mb, run_->next_sequence(),
                                             run_->session().session_id()));
      run_->StopKeeping();
      sequence = run_->Send(batch);
    }
    if (!sequence.ok()) {
      stream_status_ = sequence.status();
      return;
    }
    sent_ += batch.t_ns_size();
  }
}

void StreamRun::OnMoved(const client::RunMove& move) {
  const char* what = client::IsSessionLost(move.why) ? "is lost" : "cannot be reached any more";
  terminal_.Line(stderr, absl::StrCat("stream: session ", move.lost_session, " of run '", flags_.run_id, "' ", what, " (",
                                      absl::StatusCodeToString(move.why.code()), ": ", move.why.message(),
                                      "); the run moved to ", move.target, " as session ", move.session.session_id(),
                                      " (instance ", move.session.instance(), "): ", move.samples_resent,
                                      " samples sent again, alarms already printed not repeated, acknowledgements "
                                      "made again (move ", move.move, " of at most ", flags_.keep_run_max_moves, ")"));
}

void StreamRun::SendParsed(ParsedInput& input) {
  absl::StatusOr<std::vector<v1::SampleBatch>> batches = input.TakeBatches();
  if (batches.ok()) {
    Send(*batches);
  } else if (input_error_.empty()) {  // cannot happen after the header was checked; said if it does
    end_ = InputEnd::kBadInput;
    input_error_ = std::string(batches.status().message());
  }
}

void StreamRun::PumpInput(ParsedInput& input) {
  InputPump pump(STDIN_FILENO);
  std::string chunk, error;
  while (input_open_ && stream_status_.ok()) {
    if (stop_signal.load() != 0) {
      end_ = InputEnd::kSignal;
      break;
    }
    const InputPump::Event e = pump.Next(input.WaitAllowed(absl::Now()), &chunk, &error);
    if (e == InputPump::Event::kError) {
      end_ = InputEnd::kBadInput;
      input_error_ = absl::StrCat("reading stdin: ", error);
      break;
    }
    if (e == InputPump::Event::kData || e == InputPump::Event::kEnd) {
      const absl::Status parsed =
          e == InputPump::Event::kEnd ? input.Finish(absl::Now()) : input.Feed(chunk, absl::Now());
      Warn(input);
      if (!parsed.ok()) {
        end_ = InputEnd::kBadInput;
        input_error_ = std::string(parsed.message());
        break;
      }
      if (e == InputPump::Event::kEnd) break;
    }
    if (input.Due(absl::Now())) SendParsed(input);
  }
  SendParsed(input);  // what was parsed before the end, the rows before a bad line included
}

std::optional<Failure> StreamRun::Close() {
  if (stream_status_.ok()) stream_status_ = run_->Finish();
  session_ = run_->session();  // a moved run's
  if (!stream_status_.ok()) {
    run_->Stop();
    const client::StreamerStats stats = run_->stats();
    return FromStatus(stream_status_, absl::StrCat("streaming run '", flags_.run_id, "' (", stats.processed_through + 1,
                                                   " of ", sent_, " samples acknowledged; session ",
                                                   session_.session_id(), " left open; nothing written)"));
  }
  if (!handler_->error().ok()) return Failure{std::string(handler_->error().message())};

  const int signo = stop_signal.load();
  std::string reason = "end of input";
  if (end_ == InputEnd::kSignal) reason = absl::StrCat("hotfire stream stopped by ", strsignal(signo));
  if (end_ == InputEnd::kBadInput) reason = absl::StrCat("hotfire stream: ", input_error_);
  if (reason.size() > 200) reason.resize(200);  // within the server's bound on a close reason
  // The events the close produced (the episodes it ended) reach the handler, which prints them;
  // then the run's summary.
  absl::StatusOr<v1::RunSummary> closed = run_->Close(reason);
  run_->Stop();
  const client::StreamerStats stats = run_->stats();
  session_ = run_->session();
  if (!closed.ok()) return FromStatus(closed.status(), absl::StrCat("closing run '", flags_.run_id, "'"));
  const std::vector<v1::AlarmEvent> events(closed->alarms().begin(), closed->alarms().end());
  const std::vector<formats::AlarmEpisode> episodes = client::EpisodesFromEvents(events);
  const bool write_files = end_ != InputEnd::kBadInput;
  if (json_) {
    const LiveRunReport report{&session_,       flags_.run_id, &*closed, stats, &episodes, run_->moves(),
                               write_files && writer_ ? outputs_path_ : "", write_files ? episodes_path_ : ""};
    std::fputs(LiveRunJson(report).c_str(), stdout);
  } else {
    PrintSummary(stdout, *closed);
    PrintStreamStats(stdout, stats);
    if (run_->moves() > 0) {
      std::printf("run moved %d time%s: its session was lost with its server instance; the summary is of session %s "
                  "on %s\n",
                  run_->moves(), run_->moves() == 1 ? "" : "s", session_.session_id().c_str(),
                  session_.instance().c_str());
    }
  }

  if (end_ == InputEnd::kBadInput) {
    return Failure{absl::StrCat(input_error_, "; the ", sent_, " samples before it were streamed and session ",
                                session_.session_id(), " is closed (`hotfire sessions export --session ",
                                session_.session_id(), "` has them)",
                                flags_.out_dir.empty() ? "" : "; --out_dir is not written")};
  }
  if (absl::Status s = WriteRunFiles(writer_, outputs_path_, episodes_path_, episodes); !s.ok()) {
    return Failure{std::string(s.message())};
  }
  if (writer_ && !json_) {
    std::printf("wrote %s and %s (%zu episodes)\n", outputs_path_.c_str(), episodes_path_.c_str(), episodes.size());
  }
  if (end_ == InputEnd::kSignal) {
    return Failure{absl::StrCat("stopped by ", strsignal(signo), ": the ", sent_,
                                " samples read in whole lines were streamed and session ", session_.session_id(),
                                " is closed"),
                   128 + signo};
  }
  return std::nullopt;
}

int Report(const Failure& failure) {
  std::fprintf(stderr, "%s: %s\n", kCommand, failure.message.c_str());
  return failure.code;
}

}  // namespace

int StreamCommand(const std::vector<std::string>& args) {
  std::unique_ptr<CLI::App> app = NewCommandApp(
      "hotfire stream",
      "Reads samples in detect's CSV format (header first) from stdin as they arrive, e.g. piped from a DAQ program, "
      "streams them live into the run's session, prints alarm episodes as they arrive, closes the session at the end "
      "of input and prints its summary; --out_dir writes detect's files.");
  auto flags = std::make_unique<StreamFlags>();
  AddFlags(*app, flags.get());
  if (std::optional<int> done = ParseCommandLine(*app, args)) return *done;
  if (std::optional<int> missing = RequireFlags(*app, {"--config", "--run_id"})) return *missing;
  if (absl::Status s = CheckFlags(*flags); !s.ok()) return UsageError(*app, s.message());
  absl::StatusOr<client::ConnectionOptions> connection = ConnectionOptionsFromFlags(flags->connection);
  if (!connection.ok()) {
    return Report({std::string(connection.status().message()),
                   connection.status().code() == absl::StatusCode::kInvalidArgument ? kExitUsage : kExitError});
  }
  absl::StatusOr<RunConfig> config = formats::ReadRunConfigJson(flags->config);
  if (!config.ok()) return Report({std::string(config.status().message())});
  if (!flags->out_dir.empty()) {
    if (absl::Status created = CreateOutputDirectory(flags->out_dir); !created.ok()) {
      return Report({std::string(created.message())});
    }
  }
  formats::RecordingOptions reading;
  reading.timezone = flags->timezone;
  absl::StatusOr<formats::CsvRecordingParser> parser = formats::CsvRecordingParser::Create(kSource, reading);
  if (!parser.ok()) return Report({std::string(parser.status().message()), kExitUsage});
  InstallStopHandlers();

  StreamRun run(*flags, *config, *std::move(connection));
  ParsedInput input(*std::move(parser), &*config, flags->batch_samples, absl::Milliseconds(flags->max_delay_ms));
  // The server first: an unreachable one is said before the DAQ starts piping.
  if (std::optional<Failure> f = run.Connect()) return Report(*f);
  if (!flags->quiet) std::fprintf(stderr, "reading samples from stdin for run %s\n", flags->run_id.c_str());
  if (std::optional<Failure> f = run.ReadHead(input)) return Report(*f);
  if (std::optional<Failure> f = run.OpenSession()) return Report(*f);
  run.PumpInput(input);
  if (std::optional<Failure> f = run.Close()) return Report(*f);
  return kExitOk;
}

}  // namespace hotfire::cli
