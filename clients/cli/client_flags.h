// Flags of the `hotfire` subcommands that talk to hotfired (replay, sessions, watch): where the
// server is, the token, TLS and keepalive. The token comes from --token, else --token_file, else
// the environment variable HOTFIRE_TOKEN; it is never printed.
//
// Also the exit codes these commands share (docs/client.md): 0 done, 1 an error reported on
// stderr, 2 a usage error, 3 the session's stream was taken over by another client, 4 the
// server could not be reached.
#ifndef HOTFIRE_CLIENTS_CLI_CLIENT_FLAGS_H_
#define HOTFIRE_CLIENTS_CLI_CLIENT_FLAGS_H_

#include <string>

#include "absl/flags/declare.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "hotfire/client/connection.h"

ABSL_DECLARE_FLAG(std::string, server);
ABSL_DECLARE_FLAG(std::string, token);
ABSL_DECLARE_FLAG(std::string, token_file);
ABSL_DECLARE_FLAG(std::string, tls_ca);
ABSL_DECLARE_FLAG(std::string, tls_cert);
ABSL_DECLARE_FLAG(std::string, tls_key);
ABSL_DECLARE_FLAG(std::string, tls_server_name);
ABSL_DECLARE_FLAG(double, keepalive_s);
ABSL_DECLARE_FLAG(double, call_timeout_s);
ABSL_DECLARE_FLAG(std::string, session);
ABSL_DECLARE_FLAG(std::string, instance);

namespace hotfire::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitError = 1;
inline constexpr int kExitUsage = 2;
inline constexpr int kExitTakenOver = 3;
inline constexpr int kExitUnreachable = 4;
inline constexpr int kExitSessionLost = 5;  // ABORTED + session-lost: start the run again

// The connection flags as options. INVALID_ARGUMENT for a bad value (naming the flag),
// NOT_FOUND for an unreadable --token_file; an empty token is allowed (the server answers
// UNAUTHENTICATED, which says more than a guess here).
absl::StatusOr<client::ConnectionOptions> ConnectionOptionsFromFlags();

// The exit code for a failed call: 5 for a lost session (ABORTED with the session-lost reason:
// the server answered, the run can only start again), 3 for any other ABORTED (taken over), 4
// for UNAVAILABLE and DEADLINE_EXCEEDED (server not reachable), 1 otherwise.
int ExitCodeFor(const absl::Status& status);

// "UNAVAILABLE: failed to connect to all addresses" -> a line for a person, naming the server
// and, for the codes a person can act on, what to check.
std::string DescribeError(const absl::Status& status, const std::string& what);

}  // namespace hotfire::cli

#endif  // HOTFIRE_CLIENTS_CLI_CLIENT_FLAGS_H_
