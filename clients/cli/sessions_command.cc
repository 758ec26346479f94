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
#include <string>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/time/time.h"
#include "google/protobuf/util/time_util.h"
#include "cli_flags.h"
#include "client_flags.h"
#include "hotfire/formats/text_file.h"
#include "commands.h"
#include "hotfire/client/session_client.h"
#include "session_printing.h"

ABSL_FLAG(bool, include_closed, false, "sessions list: also the closed and expired sessions still kept");
ABSL_FLAG(bool, archived, false,
          "sessions list: the run archive (hotfired --data_dir) instead of the live sessions, newest first");
ABSL_FLAG(std::string, state, "", "sessions list: only sessions in this state (open, closed, expired, abandoned)");
ABSL_FLAG(std::string, created_after, "", "sessions list: only sessions created at or after this RFC 3339 time");
ABSL_FLAG(std::string, created_before, "", "sessions list: only sessions created before this RFC 3339 time");
ABSL_FLAG(int64_t, limit, 1000, "sessions list: at most this many rows (0: all)");
ABSL_FLAG(std::string, format, "text", "sessions get: text (a readable block) or json (the Session message)");
ABSL_FLAG(std::string, reason, "closed with hotfire sessions close", "sessions close: the reason recorded");

namespace hotfire::cli {
namespace {

constexpr char kUsage[] = "usage: hotfire sessions list|get|close|export [--session ID] [--flags]";

int Fail(const std::string& message, int code) {
  std::fprintf(stderr, "hotfire sessions: %s\n", message.c_str());
  return code;
}

int ExportBundle(client::SessionClient& client, const std::string& session_id) {
  const std::string out_dir = absl::GetFlag(FLAGS_out_dir);
  if (out_dir.empty()) return Fail("export: --out_dir is required", kExitUsage);
  std::error_code error;
  std::filesystem::create_directories(out_dir, error);
  if (error) return Fail(absl::StrCat("export: cannot create ", out_dir, ": ", error.message()), kExitError);
  absl::StatusOr<v1::RunExport> bundle = client.ExportSession(session_id);
  if (!bundle.ok()) {
    return Fail(DescribeError(bundle.status(), absl::StrCat("ExportSession ", session_id)), ExitCodeFor(bundle.status()));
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
absl::StatusOr<v1::ListSessionsRequest> ListRequestFromFlags() {
  v1::ListSessionsRequest request;
  request.set_include_closed(absl::GetFlag(FLAGS_include_closed));
  request.set_archived(absl::GetFlag(FLAGS_archived));
  request.set_bench(absl::GetFlag(FLAGS_bench));
  if (const std::string state = absl::AsciiStrToUpper(absl::GetFlag(FLAGS_state)); !state.empty()) {
    v1::SessionState parsed;
    if (!v1::SessionState_Parse(absl::StrCat("SESSION_STATE_", state), &parsed) ||
        parsed == v1::SESSION_STATE_UNSPECIFIED) {
      return absl::InvalidArgumentError(absl::StrCat("--state: open, closed, expired or abandoned, got '",
                                                     absl::GetFlag(FLAGS_state), "'"));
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
  if (absl::Status s = parse("--created_after", absl::GetFlag(FLAGS_created_after),
                             &v1::ListSessionsRequest::mutable_created_after, request);
      !s.ok()) {
    return s;
  }
  if (absl::Status s = parse("--created_before", absl::GetFlag(FLAGS_created_before),
                             &v1::ListSessionsRequest::mutable_created_before, request);
      !s.ok()) {
    return s;
  }
  return request;
}

}  // namespace

int SessionsCommand(const std::vector<std::string>& args) {
  if (args.empty()) return Fail(std::string("a subcommand is required\n") + kUsage, kExitUsage);
  const std::string& verb = args[0];
  if (verb != "list" && verb != "get" && verb != "close" && verb != "export") {
    return Fail(absl::StrCat("unknown subcommand '", verb, "'\n", kUsage), kExitUsage);
  }
  std::string session_id = absl::GetFlag(FLAGS_session);
  if (args.size() >= 2 && session_id.empty() && verb != "list") session_id = args[1];
  if (args.size() > (verb == "list" ? 1u : 2u)) return Fail(absl::StrCat("unexpected argument '", args.back(), "'"), kExitUsage);
  if (verb != "list" && session_id.empty()) return Fail(absl::StrCat(verb, ": --session is required"), kExitUsage);
  const std::string format = absl::GetFlag(FLAGS_format);
  if (format != "text" && format != "json") return Fail(absl::StrCat("--format: text or json, got '", format, "'"), kExitUsage);

  absl::StatusOr<client::ConnectionOptions> connection = ConnectionOptionsFromFlags();
  if (!connection.ok()) {
    return Fail(std::string(connection.status().message()),
                connection.status().code() == absl::StatusCode::kInvalidArgument ? kExitUsage : kExitError);
  }
  absl::StatusOr<client::SessionClient> client = client::SessionClient::Connect(*connection);
  if (!client.ok()) return Fail(std::string(client.status().message()), kExitUsage);

  if (verb == "list") {
    absl::StatusOr<v1::ListSessionsRequest> request = ListRequestFromFlags();
    if (!request.ok()) return Fail(std::string(request.status().message()), kExitUsage);
    const int64_t limit = absl::GetFlag(FLAGS_limit);
    if (limit < 0) return Fail(absl::StrCat("--limit: must be >= 0, got ", limit), kExitUsage);
    absl::StatusOr<std::vector<v1::Session>> sessions = client->ListAll(*std::move(request), limit);
    if (!sessions.ok()) return Fail(DescribeError(sessions.status(), "ListSessions"), ExitCodeFor(sessions.status()));
    PrintSessionTable(stdout, *sessions);
    return kExitOk;
  }
  if (verb == "get") {
    absl::StatusOr<v1::Session> session = client->GetSession(session_id);
    if (!session.ok()) {
      return Fail(DescribeError(session.status(), absl::StrCat("GetSession ", session_id)), ExitCodeFor(session.status()));
    }
    if (format == "json") {
      std::fputs(MessageJson(*session).c_str(), stdout);
      std::fputs("\n", stdout);
    } else {
      PrintSessionBlock(stdout, *session);
    }
    return kExitOk;
  }
  if (verb == "export") return ExportBundle(*client, session_id);
  absl::StatusOr<v1::RunSummary> summary = client->CloseSession(session_id, absl::GetFlag(FLAGS_reason));
  if (!summary.ok()) {
    return Fail(DescribeError(summary.status(), absl::StrCat("CloseSession ", session_id)), ExitCodeFor(summary.status()));
  }
  PrintSummary(stdout, *summary);
  for (const v1::AlarmEvent& e : summary->alarms()) {
    std::printf("%s\n", EventLine(e, summary->session().record().t0_ns()).c_str());
  }
  return kExitOk;
}

}  // namespace hotfire::cli
