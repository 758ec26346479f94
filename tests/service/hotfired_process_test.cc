// hotfired as a process, from the outside: started on an ephemeral loopback port with a tenants
// file, probed with hotfire-health-probe, listed by reflection, fed the reference run, reloaded
// with SIGHUP, drained with SIGTERM, served over TLS with and without client certificates, and
// refusing plaintext tokens from a non-loopback peer. Its stderr (the JSON-lines log) is read
// back and checked line by line. Every child is killed and reaped by its owner's destructor.
#include <arpa/inet.h>
#include <ifaddrs.h>
#include <net/if.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "gmock/gmock.h"
#include "grpc/reflection/v1alpha/reflection.grpc.pb.h"
#include "grpcpp/grpcpp.h"
#include "gtest/gtest.h"
#include "hotfire/v1/session_service.grpc.pb.h"
#include "process_child.h"
#include "process_hotfired.h"
#include "process_tls.h"
#include "test_server.h"
#include "test_stream.h"

namespace hotfire::service::testing {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

constexpr char kNewWriterToken[] = "bench-new-writer-token";

std::vector<std::pair<std::string, v1::Role>> BenchTokens() {
  return {{kWriterToken, v1::ROLE_WRITER}, {kViewerToken, v1::ROLE_VIEWER}};
}

std::unique_ptr<grpc::ClientContext> Context(std::string_view token, const std::string& request_id = "") {
  std::unique_ptr<grpc::ClientContext> context = TestServer::Context(token, 30);
  if (!request_id.empty()) context->AddMetadata("x-request-id", request_id);
  return context;
}

grpc::Status GetServerInfo(const std::shared_ptr<grpc::Channel>& channel, std::string_view token,
                           v1::ServerInfo* info = nullptr) {
  v1::ServerInfo ignored;
  return v1::SessionService::NewStub(channel)->GetServerInfo(Context(token).get(), v1::GetServerInfoRequest(),
                                                             info != nullptr ? info : &ignored);
}

v1::CreateSessionRequest ReferenceRequest(const std::string& run_id) {
  v1::CreateSessionRequest request;
  request.set_run_id(run_id);
  *request.mutable_config() = ReferenceRun::Get().config;
  request.mutable_config()->set_run_id(run_id);
  return request;
}

grpc::Status CloseSession(v1::SessionService::Stub& stub, const std::string& session_id,
                          const std::string& request_id = "", v1::CloseSessionResponse* closed = nullptr) {
  v1::CloseSessionRequest request;
  request.set_session_id(session_id);
  request.set_reason("end of test");
  v1::CloseSessionResponse ignored;
  return stub.CloseSession(Context(kWriterToken, request_id).get(), request, closed != nullptr ? closed : &ignored);
}

bool ReceivedNotice(const std::vector<v1::StreamResponse>& received, v1::Notice::Kind kind) {
  for (const v1::StreamResponse& r : received) {
    if (r.has_notice() && r.notice().kind() == kind) return true;
  }
  return false;
}

// A loopback port that nothing listens on (bound, then released).
int ClosedPort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t length = sizeof address;
  int port = 0;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof address) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length) == 0) {
    port = ntohs(address.sin_port);
  }
  ::close(fd);
  return port;
}

// The first IPv4 address of an interface that is up and not loopback, if any.
std::optional<std::string> NonLoopbackIpv4() {
  ifaddrs* list = nullptr;
  if (::getifaddrs(&list) != 0) return std::nullopt;
  std::optional<std::string> found;
  for (const ifaddrs* a = list; a != nullptr && !found; a = a->ifa_next) {
    if (a->ifa_addr == nullptr || a->ifa_addr->sa_family != AF_INET) continue;
    if ((a->ifa_flags & IFF_UP) == 0 || (a->ifa_flags & IFF_LOOPBACK) != 0) continue;
    const in_addr address = reinterpret_cast<const sockaddr_in*>(a->ifa_addr)->sin_addr;
    if ((ntohl(address.s_addr) >> 24) == 127) continue;
    char text[INET_ADDRSTRLEN];
    if (::inet_ntop(AF_INET, &address, text, sizeof text) != nullptr) found = text;
  }
  ::freeifaddrs(list);
  return found;
}

std::shared_ptr<grpc::ChannelCredentials> TlsCredentials(const std::string& ca, const KeyPair* client = nullptr) {
  grpc::SslCredentialsOptions options;
  options.pem_root_certs = ReadWholeFile(ca);
  if (client != nullptr) {
    options.pem_cert_chain = ReadWholeFile(client->cert);
    options.pem_private_key = ReadWholeFile(client->key);
  }
  return grpc::SslCredentials(options);
}

class HotfiredProcessTest : public ::testing::Test {
 protected:
  TempDir dir_;  // declared first: outlives the processes whose files it holds
  Hotfired hotfired_{dir_};
};

// docs/tenants.md: a tenant without a max_open_sessions quota may hold 100 open sessions by
// default (--max_tenant_open_sessions), not the server's whole --max_sessions.
TEST_F(HotfiredProcessTest, ATenantWithoutAQuotaHoldsAtMostOneHundredOpenSessionsByDefault) {
  hotfired_.WriteTenants(BenchTokens());
  ASSERT_TRUE(hotfired_.Start());
  auto stub = v1::SessionService::NewStub(hotfired_.Channel());
  for (int i = 0; i < 100; ++i) {
    v1::CreateSessionResponse created;
    const grpc::Status status =
        stub->CreateSession(Context(kWriterToken).get(), ReferenceRequest(absl::StrCat("quota-", i)), &created);
    ASSERT_TRUE(status.ok()) << i << ": " << status.error_message();
  }
  v1::CreateSessionResponse refused;
  const grpc::Status status =
      stub->CreateSession(Context(kWriterToken).get(), ReferenceRequest("quota-100"), &refused);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_THAT(status.error_message(), ::testing::HasSubstr("has 100 open, the limit is 100"));
}

TEST_F(HotfiredProcessTest, HealthProbeExitsZeroWhenServingOneForAnUnknownServiceTwoWhenUnreachable) {
  hotfired_.WriteTenants(BenchTokens());
  ASSERT_TRUE(hotfired_.Start());
  for (const std::string service : {"", "hotfire.v1.SessionService", "hotfire.liveness"}) {
    std::string out;
    EXPECT_EQ(hotfired_.Probe(service, {}, &out), 0) << "service \"" << service << "\": " << out;
    EXPECT_THAT(out, StartsWith("SERVING: ")) << service;
  }
  std::string out;
  EXPECT_EQ(hotfired_.Probe("hotfire.v1.NoSuchService", {}, &out), 1) << out;
  EXPECT_THAT(out, StartsWith("SERVICE_UNKNOWN: "));
  const int closed = ClosedPort();
  ASSERT_GT(closed, 0);
  EXPECT_EQ(hotfired_.Probe("", {}, &out, absl::StrCat("127.0.0.1:", closed)), 2) << out;
  EXPECT_THAT(out, StartsWith("UNREACHABLE"));
  // A client certificate without its key is a usage error, not a health answer.
  EXPECT_EQ(hotfired_.Probe("", {"--tls_cert=/nonexistent.pem"}, &out), 2) << out;
  EXPECT_THAT(out, HasSubstr("--tls_cert and --tls_key go together"));
}

TEST_F(HotfiredProcessTest, HealthProbeReportsAnErrorForAServerWithoutHealthChecking) {
  TestServer server;  // in-process, without gRPC's health service
  std::string out;
  EXPECT_EQ(hotfired_.Probe("", {}, &out, absl::StrCat("127.0.0.1:", server.port())), 2) << out;
  EXPECT_THAT(out, StartsWith("ERROR: "));
  EXPECT_THAT(out, HasSubstr(absl::StrCat("code ", static_cast<int>(grpc::StatusCode::UNIMPLEMENTED))));
}

TEST_F(HotfiredProcessTest, ReflectionListsTheSessionServiceAndHealth) {
  hotfired_.WriteTenants(BenchTokens());
  ASSERT_TRUE(hotfired_.Start());
  auto stub = grpc::reflection::v1alpha::ServerReflection::NewStub(hotfired_.Channel());
  grpc::ClientContext context;
  context.set_deadline(absl::ToChronoTime(absl::Now() + absl::Seconds(30)));
  auto stream = stub->ServerReflectionInfo(&context);
  grpc::reflection::v1alpha::ServerReflectionRequest request;
  request.set_list_services("");
  ASSERT_TRUE(stream->Write(request));
  stream->WritesDone();
  std::set<std::string> services;
  grpc::reflection::v1alpha::ServerReflectionResponse response;
  int responses = 0;
  while (stream->Read(&response)) {
    ++responses;
    EXPECT_TRUE(response.has_list_services_response()) << response.DebugString();
    EXPECT_TRUE(response.original_request().has_list_services());
    for (const auto& service : response.list_services_response().service()) services.insert(service.name());
  }
  const grpc::Status status = stream->Finish();
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(responses, 1);
  EXPECT_TRUE(services.count("hotfire.v1.SessionService")) << ::testing::PrintToString(services);
  EXPECT_TRUE(services.count("grpc.health.v1.Health")) << ::testing::PrintToString(services);
  EXPECT_TRUE(services.count("grpc.reflection.v1alpha.ServerReflection")) << ::testing::PrintToString(services);
}

TEST_F(HotfiredProcessTest, TheReferenceRunIsLoggedOneLinePerSessionEventNeverPerSample) {
  hotfired_.WriteTenants(BenchTokens());
  ASSERT_TRUE(hotfired_.Start());
  const std::shared_ptr<grpc::Channel> channel = hotfired_.Channel();

  v1::ServerInfo info;
  const grpc::Status info_status = GetServerInfo(channel, kWriterToken, &info);
  ASSERT_TRUE(info_status.ok()) << info_status.error_message();
  EXPECT_EQ(info.tenant(), "bench");
  EXPECT_EQ(info.role(), "writer");
  EXPECT_THAT(info.api_version(), StartsWith("hotfire.v1"));
  EXPECT_FALSE(info.version().empty());
  EXPECT_FALSE(info.draining());

  const std::vector<LogLine> listening = hotfired_.Events("listening");
  ASSERT_EQ(listening.size(), 1u);
  EXPECT_EQ(listening[0].at("port"), absl::StrCat(hotfired_.port()));
  EXPECT_EQ(listening[0].at("tls"), "false");
  EXPECT_EQ(listening[0].at("tenants"), "1");

  auto stub = v1::SessionService::NewStub(channel);
  v1::CreateSessionResponse created;
  const grpc::Status create_status =
      stub->CreateSession(Context(kWriterToken, "req-create-1").get(), ReferenceRequest("process-log"), &created);
  ASSERT_TRUE(create_status.ok()) << create_status.error_message();
  const std::string session_id = created.session().session_id();

  const ReferenceRun& run = ReferenceRun::Get();
  const int64_t n = run.recording.size();
  ASSERT_EQ(n, 60'000);
  std::vector<v1::StreamResponse> received;
  {
    TestStream stream(*stub, kWriterToken);
    ASSERT_TRUE(stream.Attach(session_id, -1, 0, v1::OUTPUT_MODE_CHANGES));
    for (int64_t begin = 0; begin < n; begin += 1'000) {
      ASSERT_TRUE(stream.Send(run.Batch(begin, std::min(n, begin + 1'000), begin)));
    }
    ASSERT_TRUE(stream.WaitProcessed(n - 1, absl::Seconds(120)));
    v1::CloseSessionResponse closed;
    const grpc::Status close_status = CloseSession(*stub, session_id, "req-close-1", &closed);
    ASSERT_TRUE(close_status.ok()) << close_status.error_message();
    EXPECT_EQ(closed.summary().session().counts().samples_processed(), n);
    EXPECT_TRUE(stream.Finish().ok());
    received = stream.Received();
  }
  int raised = 0;
  for (const v1::AlarmEvent& e : TestStream::Events(received)) raised += e.kind() == v1::AlarmEvent::KIND_RAISED;
  ASSERT_GT(raised, 0) << "the reference run has alarm episodes";

  // Every line is one flat JSON object with a time, a level and an event.
  const std::vector<std::string> raw = hotfired_.RawLog();
  for (const std::string& line : raw) {
    const std::optional<LogLine> parsed = ParseLogLine(line);
    ASSERT_TRUE(parsed.has_value()) << "not a JSON object: " << line;
    EXPECT_TRUE(parsed->count("ts") && parsed->count("level") && parsed->count("event")) << line;
  }
  // A line per alarm event and a few per session and server; none per sample or per batch (60
  // were sent).
  EXPECT_LE(raw.size(), TestStream::Events(received).size() + 8) << ::testing::PrintToString(raw);

  const std::vector<LogLine> session_created = hotfired_.Events("session_created");
  ASSERT_EQ(session_created.size(), 1u);
  EXPECT_EQ(session_created[0].at("request_id"), "req-create-1");  // the caller's x-request-id
  EXPECT_EQ(session_created[0].at("session"), session_id);
  EXPECT_EQ(session_created[0].at("run_id"), "process-log");
  EXPECT_EQ(session_created[0].at("tenant"), "bench");

  const std::vector<LogLine> attached = hotfired_.Events("stream_attached");
  ASSERT_EQ(attached.size(), 1u);
  const std::string stream_request_id = attached[0].at("request_id");
  EXPECT_THAT(stream_request_id, StartsWith("r-"));  // none given: the server's own
  EXPECT_EQ(attached[0].at("session"), session_id);

  const std::vector<LogLine> alarms = hotfired_.Events("alarm_raised");
  EXPECT_EQ(static_cast<int>(alarms.size()), raised);
  for (const LogLine& alarm : alarms) {
    EXPECT_EQ(alarm.at("request_id"), stream_request_id);
    EXPECT_EQ(alarm.at("session"), session_id);
    EXPECT_FALSE(alarm.at("detector").empty());
  }

  const std::vector<LogLine> session_closed = hotfired_.WaitForEvents("session_closed");
  ASSERT_EQ(session_closed.size(), 1u);
  EXPECT_EQ(session_closed[0].at("request_id"), "req-close-1");
  EXPECT_EQ(session_closed[0].at("session"), session_id);
  EXPECT_EQ(session_closed[0].at("samples_processed"), absl::StrCat(n));
}

TEST_F(HotfiredProcessTest, SighupReloadsTheTenantsFileAndABadFileKeepsTheOldTokens) {
  hotfired_.WriteTenants(BenchTokens());
  ASSERT_TRUE(hotfired_.Start());
  const std::shared_ptr<grpc::Channel> channel = hotfired_.Channel();
  EXPECT_EQ(GetServerInfo(channel, kNewWriterToken).error_code(), grpc::StatusCode::UNAUTHENTICATED);

  std::vector<std::pair<std::string, v1::Role>> tokens = BenchTokens();
  tokens.emplace_back(kNewWriterToken, v1::ROLE_WRITER);
  hotfired_.WriteTenants(tokens);
  ASSERT_TRUE(hotfired_.process().Signal(SIGHUP));
  ASSERT_EQ(hotfired_.WaitForEvents("tenants_reloaded").size(), 1u);
  v1::ServerInfo info;
  const grpc::Status reloaded = GetServerInfo(channel, kNewWriterToken, &info);
  EXPECT_TRUE(reloaded.ok()) << reloaded.error_message();
  EXPECT_EQ(info.tenant(), "bench");
  EXPECT_EQ(info.role(), "writer");

  ASSERT_TRUE(WriteFileAtomically(hotfired_.tenants_path(), R"({"tenants": [{"name": "Bad Name!"}]})"));
  ASSERT_TRUE(hotfired_.process().Signal(SIGHUP));
  const std::vector<LogLine> refused = hotfired_.WaitForEvents("tenants_reload_refused");
  ASSERT_EQ(refused.size(), 1u);
  EXPECT_EQ(refused[0].at("level"), "error");
  EXPECT_THAT(refused[0].at("reason"), HasSubstr("tenants[0].name"));
  EXPECT_EQ(refused[0].at("path"), hotfired_.tenants_path());
  for (const char* token : {kWriterToken, kViewerToken, kNewWriterToken}) {
    const grpc::Status still = GetServerInfo(channel, token);
    EXPECT_TRUE(still.ok()) << token << ": " << still.error_message();
  }
  EXPECT_EQ(hotfired_.Events("tenants_reloaded").size(), 1u);
  EXPECT_TRUE(hotfired_.process().running());
}

TEST_F(HotfiredProcessTest, SigtermDrainsTheOpenRunAndExitsZeroOnceItIsClosed) {
  hotfired_.WriteTenants(BenchTokens());
  ASSERT_TRUE(hotfired_.Start({"--drain_timeout_s=600"}));
  auto stub = v1::SessionService::NewStub(hotfired_.Channel());
  v1::CreateSessionResponse created;
  ASSERT_TRUE(stub->CreateSession(Context(kWriterToken).get(), ReferenceRequest("drained"), &created).ok());
  const std::string session_id = created.session().session_id();
  TestStream stream(*stub, kWriterToken);
  ASSERT_TRUE(stream.Attach(session_id));
  ASSERT_TRUE(stream.Send(ReferenceRun::Get().Batch(0, 1'000, 0)));
  ASSERT_TRUE(stream.WaitProcessed(999));

  ASSERT_TRUE(hotfired_.process().Signal(SIGTERM));
  // Health is set NOT_SERVING before the streams are told, so once the notice is here the
  // probes' answers are settled.
  ASSERT_TRUE(stream.WaitUntil([](const auto& r) { return ReceivedNotice(r, v1::Notice::KIND_DRAINING); },
                               absl::Seconds(30)));
  std::string out;
  EXPECT_EQ(hotfired_.Probe("", {}, &out), 1) << out;
  EXPECT_THAT(out, StartsWith("NOT_SERVING: "));
  EXPECT_EQ(hotfired_.Probe("hotfire.v1.SessionService", {}, &out), 1) << out;
  EXPECT_EQ(hotfired_.Probe("hotfire.liveness", {}, &out), 0) << out;  // alive: not to be killed
  v1::CreateSessionResponse refused;
  EXPECT_EQ(stub->CreateSession(Context(kWriterToken).get(), ReferenceRequest("too-late"), &refused).error_code(),
            grpc::StatusCode::UNAVAILABLE);
  v1::ServerInfo info;
  ASSERT_TRUE(GetServerInfo(hotfired_.Channel(), kViewerToken, &info).ok());
  EXPECT_TRUE(info.draining());
  // The run goes on while draining.
  ASSERT_TRUE(stream.Send(ReferenceRun::Get().Batch(1'000, 2'000, 1'000)));
  ASSERT_TRUE(stream.WaitProcessed(1'999));
  EXPECT_TRUE(hotfired_.process().running());

  ASSERT_TRUE(CloseSession(*stub, session_id).ok());
  EXPECT_TRUE(stream.Finish().ok());
  // Well before --drain_timeout_s (10 minutes).
  EXPECT_EQ(hotfired_.process().Wait(absl::Seconds(60)), std::optional<int>(0));
  EXPECT_TRUE(hotfired_.Events("session_lost_on_shutdown").empty());
  const std::vector<LogLine> stopped = hotfired_.Events("stopped");
  ASSERT_EQ(stopped.size(), 1u);
  EXPECT_EQ(stopped[0].at("sessions_lost"), "0");
}

TEST_F(HotfiredProcessTest, AtTheDrainTimeoutTheOpenRunIsLoggedAsLostAndTheServerExits) {
  hotfired_.WriteTenants(BenchTokens());
  ASSERT_TRUE(hotfired_.Start({"--drain_timeout_s=2"}));
  auto stub = v1::SessionService::NewStub(hotfired_.Channel());
  v1::CreateSessionResponse created;
  ASSERT_TRUE(stub->CreateSession(Context(kWriterToken).get(), ReferenceRequest("left-open"), &created).ok());
  const std::string session_id = created.session().session_id();
  TestStream stream(*stub, kWriterToken);
  ASSERT_TRUE(stream.Attach(session_id));
  ASSERT_TRUE(stream.Send(ReferenceRun::Get().Batch(0, 500, 0)));
  ASSERT_TRUE(stream.WaitProcessed(499));

  ASSERT_TRUE(hotfired_.process().Signal(SIGTERM));
  EXPECT_EQ(hotfired_.process().Wait(absl::Seconds(60)), std::optional<int>(0));
  EXPECT_TRUE(ReceivedNotice(stream.Received(), v1::Notice::KIND_DRAINING));
  stream.Finish();  // ended by the server's shutdown; its status is not the point here

  const std::vector<LogLine> lost = hotfired_.Events("session_lost_on_shutdown");
  ASSERT_EQ(lost.size(), 1u);
  EXPECT_EQ(lost[0].at("session"), session_id);
  EXPECT_EQ(lost[0].at("run_id"), "left-open");
  EXPECT_EQ(lost[0].at("samples_processed"), "500");
  EXPECT_EQ(lost[0].at("level"), "warning");
  EXPECT_EQ(lost[0].at("attached"), "true");  // the stream was still attached at the deadline
  const std::vector<LogLine> stopped = hotfired_.Events("stopped");
  ASSERT_EQ(stopped.size(), 1u);
  EXPECT_EQ(stopped[0].at("sessions_lost"), "1");
  // In this order: draining, then the loss, then the end.
  std::vector<std::string> order;
  for (const LogLine& line : hotfired_.Log()) {
    const std::string& event = line.at("event");
    if (event == "draining" || event == "session_lost_on_shutdown" || event == "stopped") order.push_back(event);
  }
  EXPECT_EQ(order, (std::vector<std::string>{"draining", "session_lost_on_shutdown", "stopped"}));
}

class HotfiredTlsTest : public HotfiredProcessTest {
 protected:
  void SetUp() override {
    ca_ = pki_.MakeCa("ca");
    server_ = pki_.MakeServer(ca_, "server");
    client_ = pki_.MakeClient(ca_, "bench-3");
    hotfired_.WriteTenants(BenchTokens());
  }
  TestPki pki_{dir_};
  KeyPair ca_, server_, client_;
};

TEST_F(HotfiredTlsTest, ServesTokenHoldersOverTlsAndRefusesPlaintextClients) {
  ASSERT_TRUE(hotfired_.Start({"--tls_cert=" + server_.cert, "--tls_key=" + server_.key}));
  v1::ServerInfo info;
  const grpc::Status tls = GetServerInfo(hotfired_.Channel(TlsCredentials(ca_.cert)), kWriterToken, &info);
  EXPECT_TRUE(tls.ok()) << tls.error_message();
  EXPECT_EQ(info.tenant(), "bench");
  // The certificate names localhost too.
  const grpc::Status by_name = GetServerInfo(hotfired_.Channel(TlsCredentials(ca_.cert), "localhost"), kWriterToken);
  EXPECT_TRUE(by_name.ok()) << by_name.error_message();
  EXPECT_EQ(GetServerInfo(hotfired_.Channel(), kWriterToken).error_code(), grpc::StatusCode::UNAVAILABLE);
  const grpc::Status other_name =
      GetServerInfo(hotfired_.Channel(TlsCredentials(ca_.cert), "elsewhere.example"), kWriterToken);
  EXPECT_EQ(other_name.error_code(), grpc::StatusCode::UNAVAILABLE) << "a name the certificate does not have";

  std::string out;
  EXPECT_EQ(hotfired_.Probe("hotfire.liveness", {"--tls_ca=" + ca_.cert}, &out), 0) << out;
  EXPECT_EQ(hotfired_.Probe("", {"--tls_ca=" + ca_.cert, "--tls_server_name=localhost"}, &out), 0) << out;
  EXPECT_EQ(hotfired_.Probe("hotfire.liveness", {}, &out), 2) << out;  // plaintext to a TLS port
  const std::vector<LogLine> listening = hotfired_.Events("listening");
  ASSERT_EQ(listening.size(), 1u);
  EXPECT_EQ(listening[0].at("tls"), "true");
  EXPECT_EQ(listening[0].at("client_certificates"), "false");
}

TEST_F(HotfiredTlsTest, WithAClientCaOnlyClientsWithACertificateItSignedGetIn) {
  ASSERT_TRUE(hotfired_.Start({"--tls_cert=" + server_.cert, "--tls_key=" + server_.key,
                               "--tls_client_ca=" + ca_.cert}));
  EXPECT_EQ(GetServerInfo(hotfired_.Channel(TlsCredentials(ca_.cert)), kWriterToken).error_code(),
            grpc::StatusCode::UNAVAILABLE);
  const grpc::Status with_cert = GetServerInfo(hotfired_.Channel(TlsCredentials(ca_.cert, &client_)), kWriterToken);
  EXPECT_TRUE(with_cert.ok()) << with_cert.error_message();
  // A client certificate from another CA is refused too.
  const KeyPair stranger_ca = pki_.MakeCa("stranger-ca");
  const KeyPair stranger = pki_.MakeClient(stranger_ca, "stranger");
  EXPECT_EQ(GetServerInfo(hotfired_.Channel(TlsCredentials(ca_.cert, &stranger)), kWriterToken).error_code(),
            grpc::StatusCode::UNAVAILABLE);

  std::string out;
  EXPECT_EQ(hotfired_.Probe("hotfire.liveness",
                            {"--tls_ca=" + ca_.cert, "--tls_cert=" + client_.cert, "--tls_key=" + client_.key}, &out),
            0)
      << out;
  EXPECT_EQ(hotfired_.Probe("hotfire.liveness", {"--tls_ca=" + ca_.cert}, &out), 2) << out;
  const std::vector<LogLine> listening = hotfired_.Events("listening");
  ASSERT_EQ(listening.size(), 1u);
  EXPECT_EQ(listening[0].at("client_certificates"), "true");
}

TEST_F(HotfiredTlsTest, ANewServerCertificateIsServedToNewConnectionsWithoutASignal) {
  // The server reads the files it was started with; they are replaced in place below.
  const KeyPair live{dir_.File("live.pem"), dir_.File("live.key")};
  ASSERT_TRUE(WriteFileAtomically(live.cert, ReadWholeFile(server_.cert)));
  ASSERT_TRUE(WriteFileAtomically(live.key, ReadWholeFile(server_.key)));
  ASSERT_TRUE(hotfired_.Start({"--tls_cert=" + live.cert, "--tls_key=" + live.key, "--tls_refresh_s=1"}));
  ASSERT_TRUE(GetServerInfo(hotfired_.Channel(TlsCredentials(ca_.cert)), kWriterToken).ok());
  const KeyPair new_ca = pki_.MakeCa("new-ca");
  const KeyPair renewed = pki_.MakeServer(new_ca, "server-renewed");
  EXPECT_EQ(GetServerInfo(hotfired_.Channel(TlsCredentials(new_ca.cert)), kWriterToken).error_code(),
            grpc::StatusCode::UNAVAILABLE);

  // Key first, then certificate: each file changes atomically; the watcher may see the pair
  // half-replaced for one refresh and is asked again until the new pair is served.
  ASSERT_TRUE(WriteFileAtomically(live.key, ReadWholeFile(renewed.key)));
  ASSERT_TRUE(WriteFileAtomically(live.cert, ReadWholeFile(renewed.cert)));
  grpc::Status status;
  const absl::Time deadline = absl::Now() + absl::Seconds(30);
  do {
    absl::SleepFor(absl::Milliseconds(250));
    status = GetServerInfo(hotfired_.Channel(TlsCredentials(new_ca.cert)), kWriterToken);
  } while (!status.ok() && absl::Now() < deadline);
  EXPECT_TRUE(status.ok()) << "the renewed certificate was not served within 30 s: " << status.error_message();
  // New connections no longer see the old certificate.
  EXPECT_EQ(GetServerInfo(hotfired_.Channel(TlsCredentials(ca_.cert)), kWriterToken).error_code(),
            grpc::StatusCode::UNAVAILABLE);
  EXPECT_TRUE(hotfired_.process().running());
}

TEST_F(HotfiredProcessTest, PlaintextTokensFromANonLoopbackPeerAreUnauthenticated) {
  const std::optional<std::string> address = NonLoopbackIpv4();
  if (!address.has_value()) GTEST_SKIP() << "this machine has no non-loopback IPv4 address to connect through";
  hotfired_.WriteTenants(BenchTokens());
  ASSERT_TRUE(hotfired_.Start({}, *address));
  const grpc::Status status = GetServerInfo(hotfired_.Channel(), kWriterToken);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAUTHENTICATED) << status.error_message();
  EXPECT_THAT(status.error_message(), HasSubstr("only from loopback"));
  EXPECT_THAT(status.error_message(), HasSubstr(*address));  // names the peer
  // Health needs no token: the probe is answered from anywhere.
  std::string out;
  EXPECT_EQ(hotfired_.Probe("hotfire.liveness", {}, &out), 0) << out;
}

}  // namespace
}  // namespace hotfire::service::testing
