// An in-process hotfired for the service tests: the real HotfireService, registry and tenants on
// a loopback port, with three tenants' tokens, and the reference run loaded for streaming.
#ifndef HOTFIRE_TESTS_SERVICE_TEST_SERVER_H_
#define HOTFIRE_TESTS_SERVICE_TEST_SERVER_H_

#include <fcntl.h>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "google/protobuf/util/json_util.h"
#include "grpcpp/grpcpp.h"
#include "gtest/gtest.h"
#include "hotfire/auth/token_hash.h"
#include "hotfire/formats/outputs_proto.h"
#include "hotfire/formats/recording_csv.h"
#include "hotfire/formats/run_config_proto.h"
#include "hotfire/recording.h"
#include "hotfire/run_monitor.h"
#include "hotfire/server/session_registry.h"
#include "hotfire/server/tenants.h"
#include "hotfire/service/hotfire_service.h"
#include "hotfire/service/structured_log.h"
#include "hotfire/v1/session_service.grpc.pb.h"

namespace hotfire::service::testing {

inline constexpr char kWriterToken[] = "bench-writer-token";
inline constexpr char kOperatorToken[] = "bench-operator-token";
inline constexpr char kViewerToken[] = "bench-viewer-token";
inline constexpr char kOtherWriterToken[] = "other-writer-token";

inline std::string ReadFile(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  std::string text;
  if (f == nullptr) return text;
  char buffer[65536];
  size_t n;
  while ((n = std::fread(buffer, 1, sizeof buffer, f)) > 0) text.append(buffer, n);
  std::fclose(f);
  return text;
}

// The reference run and its configuration as a client sends them.
struct ReferenceRun {
  Recording recording;
  v1::RunConfig config;

  static const ReferenceRun& Get() {
    static const ReferenceRun* run = [] {
      auto* r = new ReferenceRun;
      auto recording = formats::ReadRecordingCsv(std::string(HOTFIRE_SOURCE_DIR) +
                                                 "/tests/data/reference_run/recording.csv");
      EXPECT_TRUE(recording.ok()) << recording.status();
      r->recording = *std::move(recording);
      google::protobuf::util::JsonParseOptions options;
      auto status = google::protobuf::util::JsonStringToMessage(
          ReadFile(std::string(HOTFIRE_SOURCE_DIR) + "/configs/reference_run.json"), &r->config, options);
      EXPECT_TRUE(status.ok()) << status.ToString();
      return r;
    }();
    return *run;
  }

  // Samples [begin, end) as a batch whose first sample has sequence number `first_sequence`.
  v1::SampleBatch Batch(int64_t begin, int64_t end, int64_t first_sequence) const {
    v1::SampleBatch batch;
    batch.set_first_sequence(first_sequence);
    batch.mutable_t_ns()->Add(recording.time_ns.begin() + begin, recording.time_ns.begin() + end);
    for (size_t c = 0; c < recording.channel_names.size(); ++c) {
      v1::Column& column = *batch.add_columns();
      column.set_channel(recording.channel_names[c]);
      column.mutable_values()->Add(recording.columns[c].begin() + begin, recording.columns[c].begin() + end);
    }
    return batch;
  }

  // What the offline engine gives on samples [0, n) (row-major outputs) and its events.
  struct Offline {
    std::vector<DetectorOutput> outputs;
    std::vector<AlarmEvent> events;
    int detectors = 0;
  };
  Offline RunOffline(int64_t n, std::vector<std::pair<int64_t, bool>> arm_all_at = {}) const {
    auto core = formats::RunConfigFromProto(config);
    EXPECT_TRUE(core.ok()) << core.status();
    auto monitor = RunMonitor::Create(*core);
    EXPECT_TRUE(monitor.ok()) << monitor.status();
    Offline offline;
    offline.detectors = monitor->detector_count();
    std::vector<DetectorOutput> row(offline.detectors);
    std::vector<double> raw(recording.channel_names.size());
    size_t next_arm = 0;
    for (int64_t i = 0; i < n; ++i) {
      while (next_arm < arm_all_at.size() && arm_all_at[next_arm].first == i) {
        monitor->SetArmed(-1, arm_all_at[next_arm].second);
        ++next_arm;
      }
      for (size_t c = 0; c < raw.size(); ++c) raw[c] = recording.columns[c][i];
      monitor->Step(recording.time_ns[i], raw, row, &offline.events);
      offline.outputs.insert(offline.outputs.end(), row.begin(), row.end());
    }
    return offline;
  }
};

class TestServer {
 public:
  explicit TestServer(server::SessionLimits limits = {}, server::RegistryOptions registry_options = {},
                      ServiceOptions service_options = {}, server::QuotaDefaults quotas = {})
      : registry_(registry_options, limits), tenants_(quotas), log_(OpenLog()) {
    v1::TenantsFile file;
    AddTenant(&file, "bench", {{kWriterToken, v1::ROLE_WRITER}, {kOperatorToken, v1::ROLE_OPERATOR},
                               {kViewerToken, v1::ROLE_VIEWER}});
    AddTenant(&file, "other", {{kOtherWriterToken, v1::ROLE_WRITER}});
    EXPECT_TRUE(tenants_.LoadFromProto(file).ok());
    service_options.version = "test";
    service_ = std::make_unique<HotfireService>(service_options, &registry_, &tenants_, &log_);
    grpc::ServerBuilder builder;
    builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port_);
    builder.RegisterService(service_.get());
    server_ = builder.BuildAndStart();
    EXPECT_NE(server_, nullptr);
    channel_ = grpc::CreateChannel(absl::StrCat("127.0.0.1:", port_), grpc::InsecureChannelCredentials());
    stub_ = v1::SessionService::NewStub(channel_);
  }
  ~TestServer() {
    server_->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
    server_->Wait();
  }

  v1::SessionService::Stub& stub() { return *stub_; }
  server::SessionRegistry& registry() { return registry_; }
  HotfireService& service() { return *service_; }
  server::TenantRegistry& tenants() { return tenants_; }
  int port() const { return port_; }
  // A separate connection (a second client machine).
  std::unique_ptr<v1::SessionService::Stub> NewStub() const {
    grpc::ChannelArguments args;
    args.SetInt("grpc.test_unique_channel", ++channels_);  // never share the subchannel
    return v1::SessionService::NewStub(grpc::CreateCustomChannel(absl::StrCat("127.0.0.1:", port_),
                                                                 grpc::InsecureChannelCredentials(), args));
  }

  static std::unique_ptr<grpc::ClientContext> Context(std::string_view token, int deadline_s = 60) {
    auto context = std::make_unique<grpc::ClientContext>();
    if (!token.empty()) context->AddMetadata("authorization", absl::StrCat("Bearer ", std::string(token)));
    context->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(deadline_s));
    return context;
  }

  // Creates the reference run's session (run id `run_id`) as the bench writer.
  v1::Session CreateReference(const std::string& run_id) {
    v1::CreateSessionRequest request;
    request.set_run_id(run_id);
    *request.mutable_config() = ReferenceRun::Get().config;
    request.mutable_config()->set_run_id(run_id);
    v1::CreateSessionResponse response;
    auto context = Context(kWriterToken);
    grpc::Status status = stub_->CreateSession(context.get(), request, &response);
    EXPECT_TRUE(status.ok()) << status.error_message();
    return response.session();
  }

 private:
  static int OpenLog() {
    // The service's log lines go to a file per test binary, not into the test output.
    return ::open("/dev/null", O_WRONLY);
  }
  static void AddTenant(v1::TenantsFile* file, const std::string& name,
                        std::vector<std::pair<std::string, v1::Role>> tokens) {
    v1::Tenant& tenant = *file->add_tenants();
    tenant.set_name(name);
    for (const auto& [token, role] : tokens) {
      v1::TenantToken& t = *tenant.add_tokens();
      t.set_sha256(auth::HashToken(token));
      t.set_role(role);
      t.set_label(absl::StrCat(name, "-", v1::Role_Name(role)));
    }
  }

  server::SessionRegistry registry_;
  server::TenantRegistry tenants_;
  StructuredLog log_;
  std::unique_ptr<HotfireService> service_;
  std::unique_ptr<grpc::Server> server_;
  int port_ = 0;
  mutable int channels_ = 0;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::SessionService::Stub> stub_;
};

}  // namespace hotfire::service::testing

#endif  // HOTFIRE_TESTS_SERVICE_TEST_SERVER_H_
