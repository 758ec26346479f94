// Connection: how a bench-side client reaches hotfired. A gRPC channel (TLS when a CA file is
// given, plaintext otherwise), keepalive suited to a firing, the `authorization: Bearer <token>`
// metadata on every call, and the mapping of gRPC statuses to absl::Status.
//
// The server accepts a token over plaintext only from a loopback peer: a remote server needs
// tls_ca_file. Keepalive: the client pings every keepalive_time while a call is open, so that a
// half-open connection (a cable pulled at the bench) is noticed within keepalive_time +
// keepalive_timeout rather than at the next TCP retransmission timeout. The server refuses pings
// more frequent than its minimum ping interval (hotfired --min_ping_interval_s) by
// closing the connection with "too_many_pings": keepalive_time must be at least that interval.
//
// ConnectionOptions is a plain struct. MakeChannel and NewContext are thread-safe; a
// grpc::Channel is shared by any number of threads and calls.
#ifndef HOTFIRE_CLIENT_CONNECTION_H_
#define HOTFIRE_CLIENT_CONNECTION_H_

#include <memory>
#include <string>

#include <grpcpp/channel.h>
#include <grpcpp/client_context.h>
#include <grpcpp/support/status.h>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "hotfire/protocol/routing_metadata.h"
#include "hotfire/protocol/status_reason.h"

namespace hotfire::client {

struct ConnectionOptions {
  std::string target = "127.0.0.1:50051";  // host:port, or any gRPC target URI
  std::string token;                         // sent as `authorization: Bearer <token>`; never logged
  // TLS: with a CA file (PEM) the channel uses TLS and verifies the server against it; with a
  // certificate and key as well, the client presents them (the server verifies clients when it
  // is given a CA). Without a CA file: plaintext (loopback only, as far as the server's tokens go).
  std::string tls_ca_file;
  std::string tls_cert_file;
  std::string tls_key_file;
  std::string tls_server_name;  // overrides the name checked against the server's certificate

  // Keepalive while a call is open (no pings on an idle channel: the server would count them).
  absl::Duration keepalive_time = absl::Seconds(10);
  absl::Duration keepalive_timeout = absl::Seconds(10);
  // The channel's own reconnection backoff, capped so that a restarted server is found quickly.
  absl::Duration reconnect_backoff_initial = absl::Milliseconds(100);
  absl::Duration reconnect_backoff_max = absl::Seconds(2);
  // Deadline of every unary call (create, get, list, close, ...). Streams have none.
  absl::Duration call_timeout = absl::Seconds(10);
  int max_message_bytes = 64 << 20;  // receive limit; outputs of large batches are big

  // Routing behind a proxy that spreads runs over instances (docs/scaling.md). When not empty,
  // sent on every call (hotfire/protocol/routing_metadata.h): run_id as `x-hotfire-run-id` (the
  // proxy's hash key: set it to the run's id before CreateSession, so that creating and streaming reach one instance), instance as
  // `x-hotfire-instance` (Session.instance once the session exists: keeps the run on its
  // instance when the proxy's set of instances changes). A connection carrying them serves one
  // run; the server refuses a call naming a session of another run.
  std::string run_id;
  std::string instance;
};

// Checks the options (target not empty, a certificate and its key together and only with a CA,
// durations positive) and builds the channel. Reads the TLS files here, so a missing one is a
// NOT_FOUND naming the flag's file, before anything connects. Does not connect: gRPC connects on
// the first call.
absl::StatusOr<std::shared_ptr<grpc::Channel>> MakeChannel(const ConnectionOptions& options);

// A context for one call carrying the token (when not empty). A timeout of
// absl::InfiniteDuration() sets no deadline (streams).
std::unique_ptr<grpc::ClientContext> NewContext(const ConnectionOptions& options,
                                                absl::Duration timeout = absl::InfiniteDuration());

// gRPC's codes are absl's codes, number for number; the message is kept, and a status detail
// string, if any, is not (Hotfire's server puts everything a person needs in the message).
// With the call's context, the server's `hotfire-reason` trailer becomes the status's reason
// (StatusReason, IsSessionLost) when it is a well-formed one (protocol::ParseReasonTrailer).
absl::Status FromGrpc(const grpc::Status& status, const grpc::ClientContext* context = nullptr);

// The reason a status carries (from the hotfire-reason trailer; empty when none), and whether it
// is ABORTED with the session-lost reason: the session named is lost with the server instance
// that held it (it died, restarted, or the call reached another instance). Retrying the call
// cannot help; the run can only start again as a new session (hotfire replay does): gRPC's
// "retry at a higher level" (hotfire/protocol/status_reason.h says why this code). A take-over
// also ends a stream with ABORTED, without the reason: check IsSessionLost first. These are
// hotfire::protocol's own functions, which hotfired uses too, named here for the client's users.
using protocol::IsSessionLost;
using protocol::StatusReason;

// `status` with another message (e.g. what failed, prefixed), keeping its code and its reason.
absl::Status WithMessage(const absl::Status& status, std::string message);

}  // namespace hotfire::client

#endif  // HOTFIRE_CLIENT_CONNECTION_H_
