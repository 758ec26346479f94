// Flags of the `hotfire` subcommands that talk to hotfired (replay, sessions, watch): where the
// server is, the token, TLS and keepalive, defined once (AddConnectionFlags) and added to each
// command's parser. The token comes from --token, else --token_file, else the environment
// variable HOTFIRE_TOKEN; it is never printed.
//
// Also the exit codes these commands share (docs/client.md): 0 done, 1 an error reported on
// stderr, 2 a usage error, 3 the session's stream was taken over by another client, 4 the
// server could not be reached.
#ifndef HOTFIRE_CLIENTS_CLI_CLIENT_FLAGS_H_
#define HOTFIRE_CLIENTS_CLI_CLIENT_FLAGS_H_

#include <string>

#include <CLI/CLI.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "hotfire/client/connection.h"

namespace hotfire::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitError = 1;
inline constexpr int kExitUsage = 2;
inline constexpr int kExitTakenOver = 3;
inline constexpr int kExitUnreachable = 4;
inline constexpr int kExitSessionLost = 5;  // ABORTED + session-lost: start the run again

// The connection flags' values, defaults as in --help.
struct ConnectionFlags {
  std::string server = "127.0.0.1:50051";
  std::string token;
  std::string token_file;
  std::string tls_ca;
  std::string tls_cert;
  std::string tls_key;
  std::string tls_server_name;
  double keepalive_s = 10;
  double call_timeout_s = 10;
  std::string instance;  // only with AddConnectionFlags(..., with_instance = true)
};

// Adds --server, --token, --token_file, --tls_ca, --tls_cert, --tls_key, --tls_server_name,
// --keepalive_s, --call_timeout_s and, with `with_instance` (sessions, watch; replay routes by
// itself), --instance to `app`, storing into `*flags` (which must outlive the parse).
void AddConnectionFlags(CLI::App& app, ConnectionFlags* flags, bool with_instance);

// The connection flags as options. INVALID_ARGUMENT for a bad value (naming the flag),
// NOT_FOUND for an unreadable --token_file; an empty token is allowed (the server answers
// UNAUTHENTICATED, which says more than a guess here).
absl::StatusOr<client::ConnectionOptions> ConnectionOptionsFromFlags(const ConnectionFlags& flags);

// The exit code for a failed call: 5 for a lost session (ABORTED with the session-lost reason:
// the server answered, the run can only start again), 3 for any other ABORTED (taken over), 4
// for UNAVAILABLE and DEADLINE_EXCEEDED (server not reachable), 1 otherwise.
int ExitCodeFor(const absl::Status& status);

// "UNAVAILABLE: failed to connect to all addresses" -> a line for a person, naming the server
// (`server`, the --server it was) and, for the codes a person can act on, what to check.
std::string DescribeError(const absl::Status& status, const std::string& what, const std::string& server);

}  // namespace hotfire::cli

#endif  // HOTFIRE_CLIENTS_CLI_CLIENT_FLAGS_H_
