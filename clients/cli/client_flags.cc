#include "client_flags.h"

#include <cmath>
#include <cstdlib>

#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "absl/strings/ascii.h"
#include "hotfire/formats/text_file.h"

namespace hotfire::cli {

void AddConnectionFlags(CLI::App& app, ConnectionFlags* flags, bool with_instance) {
  app.add_option("--server", flags->server, "hotfired's address, host:port")->group("Connection");
  app.add_option("--token", flags->token,
                 "bearer token (prefer --token_file or the environment variable HOTFIRE_TOKEN: a flag shows in `ps`)")
      ->group("Connection");
  app.add_option("--token_file", flags->token_file, "file holding the bearer token (surrounding whitespace ignored)")
      ->group("Connection");
  app.add_option("--tls_ca", flags->tls_ca,
                 "PEM CA file: connect with TLS and verify the server against it (plaintext without it: the server "
                 "accepts tokens over plaintext from loopback only)")
      ->group("Connection");
  app.add_option("--tls_cert", flags->tls_cert,
                 "PEM client certificate (with --tls_key and --tls_ca), for servers verifying clients")
      ->group("Connection");
  app.add_option("--tls_key", flags->tls_key, "PEM private key of --tls_cert")->group("Connection");
  app.add_option("--tls_server_name", flags->tls_server_name,
                 "name to check the server's certificate against, if not the host of --server")
      ->group("Connection");
  app.add_option("--keepalive_s", flags->keepalive_s,
                 "seconds between the client's keepalive pings on an open stream; at least the server's minimum "
                 "ping interval, or the server closes the connection")
      ->group("Connection");
  app.add_option("--call_timeout_s", flags->call_timeout_s, "deadline of each unary call, s")->group("Connection");
  if (with_instance) {
    app.add_option("--instance", flags->instance,
                   "behind nginx routing runs over several hotfired (docs/scaling.md): the instance to reach (a "
                   "session's `instance`, e.g. hotfired-1), sent as x-hotfire-instance")
        ->group("Connection");
  }
}

absl::StatusOr<client::ConnectionOptions> ConnectionOptionsFromFlags(const ConnectionFlags& flags) {
  client::ConnectionOptions options;
  options.target = flags.server;
  if (options.target.empty()) return absl::InvalidArgumentError("--server: must not be empty");
  options.token = flags.token;
  const std::string token_file = flags.token_file;
  if (options.token.empty() && !token_file.empty()) {
    absl::StatusOr<std::string> text = formats::ReadTextFile(token_file);
    if (!text.ok()) return absl::Status(text.status().code(), absl::StrCat("--token_file: ", text.status().message()));
    options.token = std::string(absl::StripAsciiWhitespace(*text));
    if (options.token.empty()) return absl::InvalidArgumentError(absl::StrCat("--token_file: ", token_file, " is empty"));
  }
  if (options.token.empty()) {
    if (const char* env = std::getenv("HOTFIRE_TOKEN"); env != nullptr) options.token = std::string(absl::StripAsciiWhitespace(env));
  }
  options.tls_ca_file = flags.tls_ca;
  options.tls_cert_file = flags.tls_cert;
  options.tls_key_file = flags.tls_key;
  options.tls_server_name = flags.tls_server_name;
  const double keepalive = flags.keepalive_s;
  if (!std::isfinite(keepalive) || keepalive <= 0) {
    return absl::InvalidArgumentError(absl::StrCat("--keepalive_s: must be > 0, got ", keepalive));
  }
  options.keepalive_time = absl::Seconds(keepalive);
  const double timeout = flags.call_timeout_s;
  if (!std::isfinite(timeout) || timeout <= 0) {
    return absl::InvalidArgumentError(absl::StrCat("--call_timeout_s: must be > 0, got ", timeout));
  }
  options.call_timeout = absl::Seconds(timeout);
  options.instance = flags.instance;
  if (options.instance.size() > 63) {
    return absl::InvalidArgumentError(absl::StrCat("--instance: at most 63 characters, got ", options.instance.size()));
  }
  for (char c : options.instance) {
    if (!absl::ascii_isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_' && c != '.') {
      return absl::InvalidArgumentError(absl::StrCat("--instance: '", options.instance,
                                                     "' has a character outside [A-Za-z0-9_.-]"));
    }
  }
  return options;
}

int ExitCodeFor(const absl::Status& status) {
  if (client::IsSessionLost(status)) return kExitSessionLost;
  switch (status.code()) {
    case absl::StatusCode::kOk:
      return kExitOk;
    case absl::StatusCode::kAborted:
      return kExitTakenOver;
    case absl::StatusCode::kUnavailable:
    case absl::StatusCode::kDeadlineExceeded:
      return kExitUnreachable;
    default:
      return kExitError;
  }
}

std::string DescribeError(const absl::Status& status, const std::string& what, const std::string& server) {
  std::string line = absl::StrCat(what, ": ", absl::StatusCodeToString(status.code()), ": ", status.message());
  if (client::IsSessionLost(status)) {
    absl::StrAppend(&line, " (the session was lost with the server instance that held it; only a new session "
                           "for the run can go on)");
    return line;
  }
  switch (status.code()) {
    case absl::StatusCode::kUnavailable:
      absl::StrAppend(&line, " (is hotfired running at ", server, "? --server)");
      break;
    case absl::StatusCode::kUnauthenticated:
      absl::StrAppend(&line, " (check the token: --token_file, --token or HOTFIRE_TOKEN; over plaintext the "
                             "server accepts tokens from loopback only: --tls_ca)");
      break;
    case absl::StatusCode::kPermissionDenied:
      absl::StrAppend(&line, " (the token's role does not allow this call)");
      break;
    default:
      break;
  }
  return line;
}

}  // namespace hotfire::cli
