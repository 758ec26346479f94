#include "hotfire/client/connection.h"

#include <chrono>
#include <cstdint>
#include <limits>
#include <string_view>
#include <utility>

#include <grpc/grpc.h>
#include <grpcpp/create_channel.h>
#include <grpcpp/security/credentials.h>
#include <grpcpp/support/channel_arguments.h>

#include "absl/strings/cord.h"
#include "absl/strings/str_cat.h"
#include "hotfire/formats/text_file.h"
#include "hotfire/protocol/authorization.h"
#include "hotfire/protocol/routing_metadata.h"

namespace hotfire::client {
namespace {

int Milliseconds(absl::Duration d) {
  const int64_t ms = absl::ToInt64Milliseconds(d);
  return ms > std::numeric_limits<int>::max() ? std::numeric_limits<int>::max() : static_cast<int>(ms);
}

absl::StatusOr<std::string> ReadPem(const std::string& path, const char* what) {
  absl::StatusOr<std::string> text = formats::ReadTextFile(path);
  if (!text.ok()) return absl::Status(text.status().code(), absl::StrCat(what, ": ", text.status().message()));
  if (text->empty()) return absl::InvalidArgumentError(absl::StrCat(what, ": ", path, " is empty"));
  return text;
}

absl::Status CheckPositive(absl::Duration d, const char* name) {
  if (d > absl::ZeroDuration()) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrCat(name, ": must be > 0, got ", absl::FormatDuration(d)));
}

}  // namespace

absl::StatusOr<std::shared_ptr<grpc::Channel>> MakeChannel(const ConnectionOptions& options) {
  if (options.target.empty()) return absl::InvalidArgumentError("target: must not be empty");
  if (options.tls_cert_file.empty() != options.tls_key_file.empty()) {
    return absl::InvalidArgumentError("tls_cert_file and tls_key_file: give both or neither");
  }
  if (!options.tls_cert_file.empty() && options.tls_ca_file.empty()) {
    return absl::InvalidArgumentError("tls_cert_file: a client certificate needs tls_ca_file (TLS) as well");
  }
  if (!options.tls_server_name.empty() && options.tls_ca_file.empty()) {
    return absl::InvalidArgumentError("tls_server_name: only applies with tls_ca_file (TLS)");
  }
  for (const auto& [d, name] : {std::pair{options.keepalive_time, "keepalive_time"},
                                {options.keepalive_timeout, "keepalive_timeout"},
                                {options.reconnect_backoff_initial, "reconnect_backoff_initial"},
                                {options.reconnect_backoff_max, "reconnect_backoff_max"},
                                {options.call_timeout, "call_timeout"}}) {
    if (absl::Status s = CheckPositive(d, name); !s.ok()) return s;
  }
  if (options.max_message_bytes <= 0) {
    return absl::InvalidArgumentError(absl::StrCat("max_message_bytes: must be > 0, got ", options.max_message_bytes));
  }

  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_KEEPALIVE_TIME_MS, Milliseconds(options.keepalive_time));
  args.SetInt(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, Milliseconds(options.keepalive_timeout));
  args.SetInt(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 0);
  // A stream that sends nothing for a while (a paused replay) must still be pinged.
  args.SetInt(GRPC_ARG_HTTP2_MAX_PINGS_WITHOUT_DATA, 0);
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, Milliseconds(options.reconnect_backoff_initial));
  // Not GRPC_ARG_MIN_RECONNECT_BACKOFF_MS: gRPC core uses it as the minimum time a connection
  // attempt is given (default 20 s), and a small value cancels handshakes on a loaded machine
  // ("tcp handshaker shutdown").
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, Milliseconds(options.reconnect_backoff_max));
  args.SetMaxReceiveMessageSize(options.max_message_bytes);
  // Each streamer reconnects by itself; gRPC's transparent retries would hide nothing useful.
  args.SetInt(GRPC_ARG_ENABLE_RETRIES, 0);

  std::shared_ptr<grpc::ChannelCredentials> credentials;
  if (options.tls_ca_file.empty()) {
    credentials = grpc::InsecureChannelCredentials();
  } else {
    grpc::SslCredentialsOptions ssl;
    absl::StatusOr<std::string> ca = ReadPem(options.tls_ca_file, "tls_ca_file");
    if (!ca.ok()) return ca.status();
    ssl.pem_root_certs = *std::move(ca);
    if (!options.tls_cert_file.empty()) {
      absl::StatusOr<std::string> cert = ReadPem(options.tls_cert_file, "tls_cert_file");
      if (!cert.ok()) return cert.status();
      absl::StatusOr<std::string> key = ReadPem(options.tls_key_file, "tls_key_file");
      if (!key.ok()) return key.status();
      ssl.pem_cert_chain = *std::move(cert);
      ssl.pem_private_key = *std::move(key);
    }
    credentials = grpc::SslCredentials(ssl);
    if (!options.tls_server_name.empty()) args.SetSslTargetNameOverride(options.tls_server_name);
  }
  return grpc::CreateCustomChannel(options.target, credentials, args);
}

std::unique_ptr<grpc::ClientContext> NewContext(const ConnectionOptions& options, absl::Duration timeout) {
  auto context = std::make_unique<grpc::ClientContext>();
  if (!options.token.empty()) {
    context->AddMetadata(protocol::kAuthorizationMetadata, protocol::BearerAuthorization(options.token));
  }
  if (!options.run_id.empty()) context->AddMetadata(protocol::kRunIdMetadata, options.run_id);
  if (!options.instance.empty()) context->AddMetadata(protocol::kInstanceMetadata, options.instance);
  if (timeout != absl::InfiniteDuration()) {
    context->set_deadline(absl::ToChronoTime(absl::Now() + timeout));
  }
  return context;
}

absl::Status FromGrpc(const grpc::Status& status, const grpc::ClientContext* context) {
  if (status.ok()) return absl::OkStatus();
  const int code = static_cast<int>(status.error_code());
  // grpc::StatusCode and absl::StatusCode share their numbering (0..16); anything else is UNKNOWN.
  const absl::StatusCode mapped = (code >= 0 && code <= 16) ? static_cast<absl::StatusCode>(code)
                                                            : absl::StatusCode::kUnknown;
  absl::Status result(mapped, status.error_message());
  if (context == nullptr) return result;
  const auto& trailers = context->GetServerTrailingMetadata();
  const auto it = trailers.find(protocol::kReasonTrailer);
  if (it == trailers.end()) return result;
  const std::string_view reason = protocol::ParseReasonTrailer(std::string_view(it->second.data(), it->second.size()));
  return reason.empty() ? result : protocol::WithReason(std::move(result), reason);
}

absl::Status WithMessage(const absl::Status& status, std::string message) {
  absl::Status reworded(status.code(), message);
  status.ForEachPayload([&](absl::string_view url, const absl::Cord& payload) { reworded.SetPayload(url, payload); });
  return reworded;
}

}  // namespace hotfire::client
