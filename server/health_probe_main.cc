// hotfire-health-probe: asks a gRPC server's grpc.health.v1.Health/Check about one service name
// and turns the answer into an exit code, for a container's HEALTHCHECK, an orchestrator's exec
// probe, and people.
//
//   exit 0  SERVING
//   exit 1  NOT_SERVING, SERVICE_UNKNOWN (Check's NOT_FOUND) or UNKNOWN: reachable, not healthy
//   exit 2  unreachable (connection refused, TLS handshake failed, --timeout_s passed) or another
//           error (no health service, bad TLS files, --tls_cert without --tls_key), or a
//           malformed command line (an unknown flag, an unparsable --timeout_s: its message on
//           stderr, hotfire/cmdline/daemon_flags.h)
//
// It prints one line on stdout saying which.
//
// The names hotfired serves (docs/operations.md): "" and "hotfire.v1.SessionService" are
// readiness (NOT_SERVING while draining); "hotfire.liveness" is SERVING while the process runs.
#include <cstdio>
#include <fstream>
#include <iterator>
#include <memory>
#include <optional>
#include <string>

#include "absl/flags/flag.h"
#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "grpcpp/grpcpp.h"
#include "hotfire/cmdline/daemon_flags.h"
#include "hotfire/cmdline/seconds_flag.h"

ABSL_FLAG(std::string, addr, "127.0.0.1:50051", "host:port of the server");
ABSL_FLAG(std::string, service, "", "the health service name to ask about (\"\": the whole server)");
ABSL_FLAG(std::string, tls_ca, "", "PEM CA bundle to verify the server with; any --tls_* flag means TLS");
ABSL_FLAG(std::string, tls_cert, "", "PEM client certificate chain (servers that require client certificates)");
ABSL_FLAG(std::string, tls_key, "", "PEM private key of --tls_cert");
ABSL_FLAG(std::string, tls_server_name, "", "name to verify the server certificate against, if not the host of --addr");
ABSL_FLAG(double, timeout_s, 2, "deadline of the whole check in seconds, connection included");

namespace {

constexpr int kServing = 0;
constexpr int kNotServing = 1;
constexpr int kError = 2;

std::optional<std::string> ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// One line: `<WHAT>: <addr> service "<name>"`, then ` (<detail>)` when there is one.
int Report(int code, const std::string& what, const std::string& addr, const std::string& service,
           const std::string& detail = "") {
  std::printf("%s: %s service \"%s\"%s\n", what.c_str(), addr.c_str(), service.c_str(),
              detail.empty() ? "" : absl::StrCat(" (", detail, ")").c_str());
  return code;
}

// The channel credentials the flags ask for, or an error line.
std::shared_ptr<grpc::ChannelCredentials> Credentials(std::string* error) {
  const std::string ca = absl::GetFlag(FLAGS_tls_ca), cert = absl::GetFlag(FLAGS_tls_cert),
                    key = absl::GetFlag(FLAGS_tls_key), name = absl::GetFlag(FLAGS_tls_server_name);
  if (ca.empty() && cert.empty() && key.empty() && name.empty()) return grpc::InsecureChannelCredentials();
  if (cert.empty() != key.empty()) {
    *error = "--tls_cert and --tls_key go together";
    return nullptr;
  }
  grpc::SslCredentialsOptions options;  // an empty root bundle: the system's roots
  for (const auto& [path, field] : {std::pair{ca, &options.pem_root_certs}, std::pair{cert, &options.pem_cert_chain},
                                    std::pair{key, &options.pem_private_key}}) {
    if (path.empty()) continue;
    std::optional<std::string> pem = ReadFile(path);
    if (!pem.has_value()) {
      *error = absl::StrCat("cannot read TLS file ", path);
      return nullptr;
    }
    *field = *std::move(pem);
  }
  return grpc::SslCredentials(options);
}

}  // namespace

int main(int argc, char** argv) {
  hotfire::cmdline::ParseDaemonCommandLine(
      argc, argv,
      {.name = "hotfire-health-probe",
       .usage = "hotfire-health-probe [--addr 127.0.0.1:50051] [--service hotfire.liveness] "
                "[--tls_ca F [--tls_cert C --tls_key K] [--tls_server_name N]] [--timeout_s 2]\n"
                "Asks a gRPC server's grpc.health.v1 Check about one service name.\n"
                "Exit 0: SERVING; 1: NOT_SERVING or SERVICE_UNKNOWN; 2: unreachable, error or a bad command line.",
       .flags_file = __FILE__});
  const std::string addr = absl::GetFlag(FLAGS_addr), service = absl::GetFlag(FLAGS_service);
  const absl::StatusOr<absl::Duration> timeout =
      hotfire::cmdline::SecondsFlag("timeout_s", absl::GetFlag(FLAGS_timeout_s), 0.001);
  if (!timeout.ok()) {
    std::fprintf(stderr, "hotfire-health-probe: %s\n", std::string(timeout.status().message()).c_str());
    return kError;
  }

  std::string error;
  std::shared_ptr<grpc::ChannelCredentials> credentials = Credentials(&error);
  if (credentials == nullptr) return Report(kError, "ERROR", addr, service, error);
  grpc::ChannelArguments args;
  if (const std::string name = absl::GetFlag(FLAGS_tls_server_name); !name.empty()) {
    args.SetSslTargetNameOverride(name);
  }
  auto stub = grpc::health::v1::Health::NewStub(grpc::CreateCustomChannel(addr, credentials, args));

  grpc::ClientContext context;
  // Not wait_for_ready: a refused connection or a failed handshake is reported at once, with
  // gRPC's reason, rather than as a deadline; HEALTHCHECK and probes retry on their own.
  context.set_deadline(absl::ToChronoTime(absl::Now() + *timeout));
  grpc::health::v1::HealthCheckRequest request;
  request.set_service(service);
  grpc::health::v1::HealthCheckResponse response;
  const grpc::Status status = stub->Check(&context, request, &response);

  if (status.error_code() == grpc::StatusCode::NOT_FOUND) return Report(kNotServing, "SERVICE_UNKNOWN", addr, service);
  if (status.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED ||
      status.error_code() == grpc::StatusCode::UNAVAILABLE) {
    return Report(kError, "UNREACHABLE", addr, service, status.error_message());
  }
  if (!status.ok()) {
    return Report(kError, "ERROR", addr, service,
                  absl::StrCat("code ", static_cast<int>(status.error_code()), ": ", status.error_message()));
  }
  const std::string name = grpc::health::v1::HealthCheckResponse::ServingStatus_Name(response.status());
  return Report(response.status() == grpc::health::v1::HealthCheckResponse::SERVING ? kServing : kNotServing,
                name.empty() ? absl::StrCat("STATUS ", response.status()) : name, addr, service);
}
