// hotfire stream: a bench's live path with no C++ or Python of its own. A DAQ program pipes its
// samples, in detect's CSV format (header first), into `hotfire stream`, which parses them as
// they arrive (formats::CsvRecordingParser), streams them into the run's session (created with
// the configuration, idempotent on --run_id, as replay does), prints alarm episodes as they
// arrive, and at the end of the input closes the session and prints its summary; --out_dir
// writes outputs.csv and episodes.csv as `hotfire detect` would on the same samples.
//
// Batching: parsed rows are sent once --batch_samples of them are ready, and whatever has been
// parsed is sent as soon as the input pauses for --pause_ms (poll(2) on stdin), so at a slow
// rate every sample reaches the detectors within about pause_ms of its line.
//
// How it ends (docs/cli.md):
//   end of input: the last line is parsed, everything is sent, the session closed; exit 0.
//   SIGINT/SIGTERM: what was read in whole lines is sent (a line cut by the signal is dropped and
//     said so), the session closed, the files written; exit 130/143. Closed rather than left open:
//     the input is gone, and a session left open would only keep its episodes open until the
//     server expires it; `stream` never appends to a session that already holds samples.
//   a malformed line: the error names the line; the rows before it are sent and the session is
//     closed with the error as its reason (the server holds those samples: `hotfire sessions
//     export`); --out_dir is not written (detect writes nothing for such a file); exit 1.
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
#include "absl/strings/str_cat.h"
#include "absl/time/time.h"
#include "client_flags.h"
#include "command_line.h"
#include "commands.h"
#include "hotfire/client/connection.h"
#include "hotfire/client/episodes_from_events.h"
#include "hotfire/client/recording_batcher.h"
#include "hotfire/client/retry.h"
#include "hotfire/client/run_session.h"
#include "hotfire/client/sample_streamer.h"
#include "hotfire/client/session_client.h"
#include "hotfire/formats/csv_recording_parser.h"
#include "hotfire/formats/recording_reader.h"
#include "hotfire/formats/run_config_json.h"
#include "input_pump.h"
#include "live_run.h"
#include "session_printing.h"

namespace hotfire::cli {
namespace {

constexpr char kCommand[] = "hotfire stream";
constexpr char kSource[] = "stdin";

// The signal that asked to stop (SIGINT, SIGTERM), 0 while none. Set by the handler, read by the
// input loop within one --pause_ms.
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
  int64_t pause_ms = 20;
  bool quiet = false;
  std::string bench;
  std::string operator_name;
  std::string timezone;
  int64_t max_unacked_samples = 20'000;
  double give_up_s = 300;
  ConnectionFlags connection;
  RunConfig config_value;  // read from `config`
};

void AddFlags(CLI::App& app, StreamFlags* f) {
  app.add_option("--config", f->config, "JSON run configuration of the session (docs/configuration.md)");
  app.add_option("--run_id", f->run_id, "the run's id, the session's idempotency key");
  app.add_option("--out_dir", f->out_dir,
                 "at the end, write outputs.csv and episodes.csv here, byte for byte detect's on the same samples");
  app.add_option("--batch_samples", f->batch_samples, "send once this many rows are parsed");
  app.add_option("--pause_ms", f->pause_ms,
                 "send what has been parsed when stdin is quiet this long, ms (keeps alarms live at slow rates)");
  app.add_flag("--quiet", f->quiet, "print nothing on stderr but errors and warnings");
  app.add_option("--bench", f->bench, "RunRecord.bench, e.g. mascotte");
  app.add_option("--operator_name", f->operator_name, "RunRecord's operator: who runs the test");
  app.add_option("--timezone", f->timezone,
                 "IANA zone of datetime times without a UTC offset (default: UTC, with a warning)");
  app.add_option("--max_unacked_samples", f->max_unacked_samples,
                 "samples sent and not yet acknowledged before reading stdin waits");
  app.add_option("--give_up_s", f->give_up_s, "stop reconnecting after the stream has been down this long, s");
  AddConnectionFlags(app, &f->connection, /*with_instance=*/false);
}

absl::Status CheckFlags(const StreamFlags& f) {
  if (f.batch_samples < 1 || f.batch_samples > 1'000'000) {
    return absl::InvalidArgumentError(absl::StrCat("--batch_samples: must be in [1, 1000000], got ", f.batch_samples));
  }
  if (f.pause_ms < 1 || f.pause_ms > 10'000) {
    return absl::InvalidArgumentError(absl::StrCat("--pause_ms: must be in [1, 10000], got ", f.pause_ms));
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

client::BackoffOptions RetryBackoff(const StreamFlags& flags) {
  client::BackoffOptions backoff;
  backoff.give_up_after = absl::Seconds(flags.give_up_s);
  return backoff;
}

client::RetryListener RetryLog(const StreamFlags& flags, const std::string& what) {
  return [&flags, what](const absl::Status& status, absl::Duration delay) {
    if (!flags.quiet) {
      std::fprintf(stderr, "stream: %s: %s; trying again in %s\n", what.c_str(), status.ToString().c_str(),
                   absl::FormatDuration(delay).c_str());
    }
  };
}

void PrintWarnings(std::vector<std::string> warnings) {
  for (const std::string& w : warnings) std::fprintf(stderr, "warning: %s: %s\n", kSource, w.c_str());
}

// Why the input loop ended.
enum class InputEnd { kEnd, kSignal, kBadInput, kReadError };

// Parsed stdin and what is waiting to be sent: feeds the parser chunk by chunk and turns the rows
// it has into the configuration's batches.
class ParsedInput {
 public:
  ParsedInput(formats::CsvRecordingParser parser, const RunConfig* config, int64_t batch_samples)
      : parser_(std::move(parser)), config_(config), batch_samples_(batch_samples) {}

  formats::CsvRecordingParser& parser() { return parser_; }

  // Feeds `bytes`; the parser's error (naming the line) as it is.
  absl::Status Feed(std::string_view bytes) { return parser_.Feed(bytes); }
  absl::Status Finish() { return parser_.Finish(); }
  bool full_batch_ready() const { return parser_.pending_rows() >= batch_samples_; }
  int64_t pending() const { return parser_.pending_rows(); }

  // The rows parsed so far as batches of at most batch_samples, in order, or the mapping's
  // error (a configured channel without a column).
  absl::StatusOr<std::vector<v1::SampleBatch>> TakeBatches() {
    formats::SampleBlock block;
    parser_.TakeRows(&block);
    std::vector<v1::SampleBatch> batches;
    if (block.size() == 0) return batches;
    Recording rows;
    rows.channel_names = parser_.channel_names();
    rows.time_ns = std::move(block.time_ns);
    rows.columns = std::move(block.columns);
    absl::StatusOr<client::RecordingBatcher> batcher = client::RecordingBatcher::Create(rows, *config_, batch_samples_);
    if (!batcher.ok()) return batcher.status();
    for (int64_t b = 0; b < batcher->batch_count(); ++b) batches.push_back(batcher->Batch(b));
    return batches;
  }

 private:
  formats::CsvRecordingParser parser_;
  const RunConfig* config_;
  const int64_t batch_samples_;
};

// Reads stdin until the first sample is parsed (the session's T0), the input ends, or a signal
// or an error stops it. OK with `*first` holding the first batches; otherwise the message.
struct Head {
  InputEnd end = InputEnd::kEnd;
  std::string error;
  std::vector<v1::SampleBatch> first;
};

Head ReadHead(InputPump& pump, ParsedInput& input) {
  Head head;
  std::string chunk, error;
  for (;;) {
    if (const int signo = stop_signal.load(); signo != 0) {
      head.end = InputEnd::kSignal;
      return head;
    }
    const InputPump::Event e = pump.Next(&chunk, &error);
    if (e == InputPump::Event::kError) {
      head.end = InputEnd::kReadError;
      head.error = absl::StrCat("reading stdin: ", error);
      return head;
    }
    absl::Status parsed = e == InputPump::Event::kEnd ? input.Finish() : input.Feed(chunk);
    if (parsed.ok() && input.parser().header_read() && (input.pending() > 0 || e == InputPump::Event::kEnd)) {
      // The header names the channels: a configured one missing is the first thing to say.
      absl::StatusOr<std::vector<v1::SampleBatch>> batches = input.TakeBatches();
      if (!batches.ok()) {
        head.end = InputEnd::kBadInput;
        head.error = absl::StrCat(kSource, ": ", batches.status().message());
        return head;
      }
      head.first = *std::move(batches);
      if (!head.first.empty() || e == InputPump::Event::kEnd) return head;
    }
    if (!parsed.ok()) {
      head.end = InputEnd::kBadInput;
      head.error = std::string(parsed.message());
      return head;
    }
    if (e == InputPump::Event::kEnd) return head;  // no header: nothing at all came
  }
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
    return Fail(std::string(connection.status().message()),
                connection.status().code() == absl::StatusCode::kInvalidArgument ? kExitUsage : kExitError);
  }
  absl::StatusOr<RunConfig> config = formats::ReadRunConfigJson(flags->config);
  if (!config.ok()) return Fail(std::string(config.status().message()));
  flags->config_value = *std::move(config);
  const std::string& run_id = flags->run_id;
  if (!flags->out_dir.empty()) {
    std::error_code error;
    std::filesystem::create_directories(flags->out_dir, error);
    if (error) return Fail(absl::StrCat("cannot create --out_dir '", flags->out_dir, "': ", error.message()));
  }
  InstallStopHandlers();

  // The server first: an unreachable one is said before the DAQ starts piping.
  connection->run_id = run_id;  // routing by run behind a proxy (docs/scaling.md)
  absl::StatusOr<client::SessionClient> sessions = client::SessionClient::Connect(*connection);
  if (!sessions.ok()) return Fail(std::string(sessions.status().message()), kExitUsage);
  const std::string info_call = absl::StrCat("GetServerInfo on ", connection->target);
  const absl::StatusOr<v1::ServerInfo> info = client::RetryIdempotent<v1::ServerInfo>(
      sessions->channel(), RetryBackoff(*flags), [&] { return sessions->GetServerInfo(); },
      RetryLog(*flags, info_call));
  if (!info.ok()) return FailStatus(info.status(), info_call, connection->target);
  if (const int32_t max_batch = info->limits().max_batch_samples(); max_batch > 0 && flags->batch_samples > max_batch) {
    return Fail(absl::StrCat("--batch_samples: ", flags->batch_samples, " exceeds the server's limit of ", max_batch),
                kExitUsage);
  }

  formats::RecordingOptions reading;
  reading.timezone = flags->timezone;
  absl::StatusOr<formats::CsvRecordingParser> parser = formats::CsvRecordingParser::Create(kSource, reading);
  if (!parser.ok()) return Fail(std::string(parser.status().message()), kExitUsage);
  ParsedInput input(*std::move(parser), &flags->config_value, flags->batch_samples);
  InputPump pump(STDIN_FILENO, absl::Milliseconds(flags->pause_ms));
  if (!flags->quiet) std::fprintf(stderr, "reading samples from stdin for run %s\n", run_id.c_str());
  Head head = ReadHead(pump, input);
  PrintWarnings(input.parser().TakeWarnings());
  if (head.end == InputEnd::kSignal) {
    return Fail(absl::StrCat("stopped by ", strsignal(stop_signal.load()), " before the first sample; no session was created"),
                128 + stop_signal.load());
  }
  if (head.end != InputEnd::kEnd) return Fail(absl::StrCat(head.error, "; no session was created"));
  if (head.first.empty()) {
    return Fail(input.parser().header_read()
                    ? "stdin: a header and no samples: nothing to stream; no session was created"
                    : "stdin: empty (no header, no samples): nothing to stream; no session was created");
  }

  // The session, with the first sample's time as the run's T0.
  v1::RunRecord record;
  record.set_t0_ns(head.first.front().t_ns(0));
  record.set_bench(flags->bench);
  record.set_operator_name(flags->operator_name);
  record.set_description("streamed from stdin by hotfire stream");
  const std::string creating = absl::StrCat("CreateSession for run '", run_id, "'");
  absl::StatusOr<v1::CreateSessionResponse> created = client::CreateRunSession(
      *sessions, run_id, flags->config_value, record, RetryBackoff(*flags), RetryLog(*flags, creating));
  if (!created.ok()) return FailStatus(created.status(), creating, connection->target);
  const v1::Session session = created->session();
  if (absl::Status fresh = client::CheckSessionIsFresh(session, run_id, "stream with another --run_id",
                                                       "an earlier stream of this run");
      !fresh.ok()) {
    return Fail(std::string(fresh.message()));
  }
  if (!flags->quiet) {
    std::fprintf(stderr, "session %s for run %s %s on %s, instance %s (%s)\n", session.session_id().c_str(),
                 run_id.c_str(), created->created() ? "created" : "found again", connection->target.c_str(),
                 session.instance().empty() ? "unnamed" : session.instance().c_str(), info->version().c_str());
  }
  connection->instance = session.instance();  // the proxy's pin from now on
  const client::SessionClient run_calls(sessions->channel(), *connection);

  const std::string outputs_path = flags->out_dir.empty() ? "" : flags->out_dir + "/outputs.csv";
  const std::string episodes_path = flags->out_dir.empty() ? "" : flags->out_dir + "/episodes.csv";
  std::optional<formats::OutputsCsvWriter> writer;
  if (!flags->out_dir.empty()) {
    absl::StatusOr<formats::OutputsCsvWriter> opened = OpenOutputsWriter(session, outputs_path);
    if (!opened.ok()) return Fail(std::string(opened.status().message()));
    writer.emplace(*std::move(opened));
  }
  Terminal terminal(/*progress=*/false, stdout);
  LiveRunHandler handler("stream", session.detectors_size(), writer ? &*writer : nullptr, session.record().t0_ns(),
                         &terminal);
  const client::StreamerOptions options = client::StreamerOptionsFor(
      *info, v1::OUTPUT_MODE_EVERY_SAMPLE, "hotfire-stream/0.1", flags->max_unacked_samples,
      absl::Seconds(flags->give_up_s));
  absl::StatusOr<std::unique_ptr<client::SampleStreamer>> streamer =
      client::SampleStreamer::Start(sessions->channel(), *connection, session.session_id(), &handler, options);
  if (!streamer.ok()) return FailStatus(streamer.status(), "StreamSamples", connection->target);

  // The input loop: send full batches as they are parsed, everything parsed when stdin pauses.
  absl::Status stream_status;
  int64_t sent = 0;
  auto send = [&](const std::vector<v1::SampleBatch>& batches) {
    for (const v1::SampleBatch& batch : batches) {
      if (!stream_status.ok()) return;
      absl::StatusOr<int64_t> sequence = (*streamer)->Send(batch);
      if (!sequence.ok()) {
        stream_status = sequence.status();
        return;
      }
      sent += batch.t_ns_size();
    }
  };
  auto send_parsed = [&]() -> absl::Status {
    absl::StatusOr<std::vector<v1::SampleBatch>> batches = input.TakeBatches();
    if (!batches.ok()) return batches.status();
    send(*batches);
    return absl::OkStatus();
  };
  send(head.first);
  InputEnd end = InputEnd::kEnd;
  std::string input_error;
  std::string chunk, error;
  while (stream_status.ok()) {
    if (stop_signal.load() != 0) {
      end = InputEnd::kSignal;
      break;
    }
    const InputPump::Event e = pump.Next(&chunk, &error);
    if (e == InputPump::Event::kError) {
      end = InputEnd::kReadError;
      input_error = absl::StrCat("reading stdin: ", error);
      break;
    }
    if (e == InputPump::Event::kPause) {
      if (absl::Status s = send_parsed(); !s.ok()) input_error = std::string(s.message());
      continue;
    }
    absl::Status parsed = e == InputPump::Event::kEnd ? input.Finish() : input.Feed(chunk);
    PrintWarnings(input.parser().TakeWarnings());
    if (!parsed.ok()) {
      end = InputEnd::kBadInput;
      input_error = std::string(parsed.message());
      break;
    }
    if (e == InputPump::Event::kEnd) break;
    if (input.full_batch_ready()) {
      if (absl::Status s = send_parsed(); !s.ok()) input_error = std::string(s.message());
    }
  }
  // What was parsed before the end (the rows before a bad line included) is sent.
  if (absl::Status s = send_parsed(); !s.ok() && input_error.empty()) input_error = std::string(s.message());
  if (stream_status.ok()) stream_status = (*streamer)->Finish();
  (*streamer)->Stop();
  const client::StreamerStats stats = (*streamer)->stats();
  if (!stream_status.ok()) {
    return FailStatus(stream_status,
                      absl::StrCat("streaming run '", run_id, "' (", stats.processed_through + 1, " of ", sent,
                                   " samples acknowledged; session ", session.session_id(),
                                   " left open; nothing written)"),
                      connection->target);
  }
  if (!handler.error().ok()) return Fail(std::string(handler.error().message()));

  const int signo = stop_signal.load();
  std::string reason = "end of input";
  if (end == InputEnd::kSignal) reason = absl::StrCat("hotfire stream stopped by ", strsignal(signo));
  if (end == InputEnd::kBadInput || end == InputEnd::kReadError) reason = absl::StrCat("hotfire stream: ", input_error);
  if (reason.size() > 200) reason.resize(200);  // the server bounds a close reason's length
  absl::StatusOr<v1::RunSummary> closed = client::RetryIdempotent<v1::RunSummary>(
      sessions->channel(), RetryBackoff(*flags), [&] { return run_calls.CloseSession(session.session_id(), reason); },
      RetryLog(*flags, absl::StrCat("CloseSession ", session.session_id())));
  if (!closed.ok()) return FailStatus(closed.status(), absl::StrCat("CloseSession ", session.session_id()), connection->target);
  const uint64_t seen = handler.events().empty() ? 0 : handler.events().back().id();
  for (const v1::AlarmEvent& e : client::EventsAfter(*closed, seen)) {
    if (e.kind() != v1::AlarmEvent::KIND_ACKNOWLEDGED) terminal.Line(stdout, EventLine(e, session.record().t0_ns()));
  }
  PrintSummary(stdout, *closed);
  PrintStreamStats(stdout, stats);

  if (end == InputEnd::kBadInput || end == InputEnd::kReadError || !input_error.empty()) {
    return Fail(absl::StrCat(input_error, "; the ", sent, " samples before it were streamed and session ",
                             session.session_id(), " is closed (`hotfire sessions export --session ",
                             session.session_id(), "` has them)",
                             flags->out_dir.empty() ? "" : "; --out_dir is not written"));
  }
  const std::vector<v1::AlarmEvent> events(closed->alarms().begin(), closed->alarms().end());
  const std::vector<formats::AlarmEpisode> episodes = client::EpisodesFromEvents(events);
  if (absl::Status s = WriteRunFiles(writer, outputs_path, episodes_path, episodes); !s.ok()) {
    return Fail(std::string(s.message()));
  }
  if (writer) std::printf("wrote %s and %s (%zu episodes)\n", outputs_path.c_str(), episodes_path.c_str(), episodes.size());
  if (end == InputEnd::kSignal) {
    return Fail(absl::StrCat("stopped by ", strsignal(signo), ": the ", sent,
                             " samples read in whole lines were streamed and session ", session.session_id(),
                             " is closed"),
                128 + signo);
  }
  return kExitOk;
}

}  // namespace hotfire::cli
