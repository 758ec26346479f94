// hotfire sessions list|get|close|export: the caller's tenant's sessions on hotfired.
//   list   a table of the sessions, newest first (--include_closed: the kept summaries too;
//          --archived: the run archive, runs closed long ago; --bench, --state,
//          --created_after/--created_before filter; --limit bounds the rows)
//   get    one session (--session or the first argument) as a readable block, or --format json
//   close  closes a session (--reason) and prints the run's summary
//   export the post-test bundle into --out_dir: export.json (the RunExport: summary, build,
//          configuration hash, alarms with acknowledgements, controls) and
//          effective_config.json, which `hotfire detect --config` runs on the recording to
//          reproduce the session's outputs and episodes
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/time/time.h"
#include "google/protobuf/util/time_util.h"
#include "client_flags.h"
#include "command_line.h"
#include "hotfire/formats/text_file.h"
#include "commands.h"
#include "hotfire/client/session_client.h"
#include "session_printing.h"

namespace hotfire::cli {
namespace {

// Every verb's flags (each verb's parser takes only its own, and the connection's).
struct SessionsFlags {
  ConnectionFlags connection;
  std::string session_flag, session_arg;
  bool include_closed = false;
  bool archived = false;
  std::string bench, state, created_after, created_before;
  int64_t limit = 1000;
  OutputFormat format = OutputFormat::kText;
  std::string reason = "closed with hotfire sessions close";
  std::string out_dir;
};

void AddSessionFlags(CLI::App& verb, SessionsFlags* f) {
  verb.add_option("--session", f->session_flag, "session id (from `hotfire sessions list` or replay's output)");
  verb.add_option("session", f->session_arg, "the session id, if not given as --session");
}

int Fail(const std::string& message, int code) {
  std::fprintf(stderr, "hotfire sessions: %s\n", message.c_str());
  return code;
}

int ExportBundle(client::SessionClient& client, const std::string& session_id, const SessionsFlags& flags) {
  const std::string& out_dir = flags.out_dir;
  if (absl::Status created = CreateOutputDirectory(out_dir); !created.ok()) {
    return Fail(absl::StrCat("export: ", created.message()), kExitError);
  }
  absl::StatusOr<v1::RunExport> bundle = client.ExportSession(session_id);
  if (!bundle.ok()) {
    return Fail(DescribeError(bundle.status(), absl::StrCat("ExportSession ", session_id), flags.connection.server), ExitCodeFor(bundle.status()));
  }
  for (const auto& [name, text] : {std::pair<std::string, std::string>{"export.json", MessageJson(*bundle)},
                                   {"effective_config.json", MessageJson(bundle->effective_config())}}) {
    const std::string path = absl::StrCat(out_dir, "/", name);
    if (absl::Status s = formats::WriteTextFileAtomically(path, text); !s.ok()) {
      return Fail(std::string(s.message()), kExitError);
    }
  }
  std::printf("wrote %s/export.json and %s/effective_config.json (configuration sha256 %s, %d alarm events)\n",
              out_dir.c_str(), out_dir.c_str(), bundle->effective_config_sha256().c_str(),
              bundle->summary().alarms_size());
  return kExitOk;
}

// The list request from the flags; INVALID_ARGUMENT naming the flag.
absl::StatusOr<v1::ListSessionsRequest> ListRequestFromFlags(const SessionsFlags& f) {
  v1::ListSessionsRequest request;
  request.set_include_closed(f.include_closed);
  request.set_archived(f.archived);
  request.set_bench(f.bench);
  if (const std::string state = absl::AsciiStrToUpper(f.state); !state.empty()) {
    v1::SessionState parsed;
    if (!v1::SessionState_Parse(absl::StrCat("SESSION_STATE_", state), &parsed) ||
        parsed == v1::SESSION_STATE_UNSPECIFIED) {
      return absl::InvalidArgumentError(absl::StrCat("--state: open, closed, expired or abandoned, got '",
                                                     f.state, "'"));
    }
    request.set_state(parsed);
    // A state other than open implies the closed summaries.
    if (parsed != v1::SESSION_STATE_OPEN) request.set_include_closed(true);
  }
  const auto parse = [](const char* flag, const std::string& text,
                         google::protobuf::Timestamp* (v1::ListSessionsRequest::*field)(),
                         v1::ListSessionsRequest& into) -> absl::Status {
    if (text.empty()) return absl::OkStatus();
    absl::Time time;
    std::string error;
    if (!absl::ParseTime(absl::RFC3339_full, text, &time, &error)) {
      return absl::InvalidArgumentError(
          absl::StrCat(flag, ": '", text, "' is not an RFC 3339 time like 2026-12-01T00:00:00Z (", error, ")"));
    }
    *(into.*field)() = google::protobuf::util::TimeUtil::NanosecondsToTimestamp(absl::ToUnixNanos(time));
    return absl::OkStatus();
  };
  if (absl::Status s = parse("--created_after", f.created_after,
                             &v1::ListSessionsRequest::mutable_created_after, request);
      !s.ok()) {
    return s;
  }
  if (absl::Status s = parse("--created_before", f.created_before,
                             &v1::ListSessionsRequest::mutable_created_before, request);
      !s.ok()) {
    return s;
  }
  return request;
}

// The sessions as one JSON document: {"sessions": [Session, ...]}, each as protobuf's JSON.
std::string SessionListJson(const std::vector<v1::Session>& sessions) {
  std::string json = "{\"sessions\": [";
  for (size_t i = 0; i < sessions.size(); ++i) absl::StrAppend(&json, i == 0 ? "\n" : ",\n", MessageJson(sessions[i]));
  absl::StrAppend(&json, "]}\n");
  return json;
}

}  // namespace

int SessionsCommand(const std::vector<std::string>& args) {
  std::unique_ptr<CLI::App> app = NewCommandApp(
      "hotfire sessions", "Your tenant's sessions on hotfired: list, get, close or export one.");
  SessionsFlags flags;
  CLI::App* list = AddVerb(*app, "list", "A table of the sessions, newest first (--format json: the Session messages).");
  list->add_flag("--include_closed", flags.include_closed, "also the closed and expired sessions still kept");
  list->add_flag("--archived", flags.archived,
                 "the run archive (hotfired --data_dir) instead of the live sessions, newest first");
  list->add_option("--bench", flags.bench, "only that bench's sessions (RunRecord.bench)");
  list->add_option("--state", flags.state, "only sessions in this state (open, closed, expired, abandoned)");
  list->add_option("--created_after", flags.created_after, "only sessions created at or after this RFC 3339 time");
  list->add_option("--created_before", flags.created_before, "only sessions created before this RFC 3339 time");
  list->add_option("--limit", flags.limit, "at most this many rows (0: all)");
  AddFormatFlag(*list, &flags.format);
  CLI::App* get = AddVerb(*app, "get", "One session as a readable block, or --format json (the Session message).");
  AddSessionFlags(*get, &flags);
  AddFormatFlag(*get, &flags.format);
  CLI::App* close = AddVerb(*app, "close", "Closes a session (its open episodes end) and prints the run's summary.");
  AddSessionFlags(*close, &flags);
  close->add_option("--reason", flags.reason, "the reason recorded");
  AddFormatFlag(*close, &flags.format);
  CLI::App* exporter = AddVerb(
      *app, "export",
      "The post-test bundle into --out_dir: export.json (the RunExport) and effective_config.json, which `hotfire "
      "detect --config` runs on the recording to reproduce the session's outputs and episodes.");
  AddSessionFlags(*exporter, &flags);
  exporter->add_option("--out_dir", flags.out_dir, "directory for export.json and effective_config.json");
  for (CLI::App* verb : {list, get, close, exporter}) AddConnectionFlags(*verb, &flags.connection, /*with_instance=*/true);
  if (std::optional<int> done = ParseCommandLine(*app, args)) return *done;
  CLI::App& used = *app->get_subcommands().front();
  const std::string verb = used.get_name();
  if (!flags.session_flag.empty() && !flags.session_arg.empty()) {
    return UsageError(used, absl::StrCat("unexpected argument '", flags.session_arg, "' (--session is given)"));
  }
  const std::string session_id = flags.session_flag.empty() ? flags.session_arg : flags.session_flag;
  if (verb != "list" && session_id.empty()) return UsageError(used, "--session is required");
  if (verb == "export") {
    if (std::optional<int> missing = RequireFlags(used, {"--out_dir"})) return *missing;
  }
  const OutputFormat format = flags.format;
  const std::string& server = flags.connection.server;

  absl::StatusOr<client::ConnectionOptions> connection = ConnectionOptionsFromFlags(flags.connection);
  if (!connection.ok()) {
    return Fail(std::string(connection.status().message()),
                connection.status().code() == absl::StatusCode::kInvalidArgument ? kExitUsage : kExitError);
  }
  absl::StatusOr<client::SessionClient> client = client::SessionClient::Connect(*connection);
  if (!client.ok()) return Fail(std::string(client.status().message()), kExitUsage);

  if (verb == "list") {
    absl::StatusOr<v1::ListSessionsRequest> request = ListRequestFromFlags(flags);
    if (!request.ok()) return UsageError(used, request.status().message());
    const int64_t limit = flags.limit;
    if (limit < 0) return UsageError(used, absl::StrCat("--limit: must be >= 0, got ", limit));
    absl::StatusOr<std::vector<v1::Session>> sessions = client->ListAll(*std::move(request), limit);
    if (!sessions.ok()) return Fail(DescribeError(sessions.status(), "ListSessions", server), ExitCodeFor(sessions.status()));
    if (format == OutputFormat::kJson) {
      std::fputs(SessionListJson(*sessions).c_str(), stdout);
    } else {
      PrintSessionTable(stdout, *sessions);
    }
    return kExitOk;
  }
  if (verb == "get") {
    absl::StatusOr<v1::Session> session = client->GetSession(session_id);
    if (!session.ok()) {
      return Fail(DescribeError(session.status(), absl::StrCat("GetSession ", session_id), server),
                  ExitCodeFor(session.status()));
    }
    if (format == OutputFormat::kJson) {
      std::fputs(MessageJson(*session).c_str(), stdout);
      std::fputs("\n", stdout);
    } else {
      PrintSessionBlock(stdout, *session);
    }
    return kExitOk;
  }
  if (verb == "export") return ExportBundle(*client, session_id, flags);
  absl::StatusOr<v1::RunSummary> summary = client->CloseSession(session_id, flags.reason);
  if (!summary.ok()) {
    return Fail(DescribeError(summary.status(), absl::StrCat("CloseSession ", session_id), server),
                ExitCodeFor(summary.status()));
  }
  if (format == OutputFormat::kJson) {
    std::fputs(MessageJson(*summary).c_str(), stdout);
    std::fputs("\n", stdout);
    return kExitOk;
  }
  PrintSummary(stdout, *summary);
  for (const v1::AlarmEvent& e : summary->alarms()) {
    std::printf("%s\n", EventLine(e, summary->session().record().t0_ns()).c_str());
  }
  return kExitOk;
}

}  // namespace hotfire::cli
