#include "hotfire/metrics/grpc_metrics_interceptor.h"

#include <array>
#include <chrono>

#include "absl/strings/string_view.h"
#include "absl/strings/strip.h"
#include "google/protobuf/descriptor.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::metrics {
namespace {

// The canonical names of grpc::StatusCode 0..16.
constexpr std::array<std::string_view, 17> kCodeNames = {
    "OK",        "CANCELLED",         "UNKNOWN",           "INVALID_ARGUMENT", "DEADLINE_EXCEEDED", "NOT_FOUND",
    "ALREADY_EXISTS", "PERMISSION_DENIED", "RESOURCE_EXHAUSTED", "FAILED_PRECONDITION", "ABORTED",
    "OUT_OF_RANGE", "UNIMPLEMENTED", "INTERNAL", "UNAVAILABLE", "DATA_LOSS", "UNAUTHENTICATED"};

class MetricsInterceptor final : public grpc::experimental::Interceptor {
 public:
  MetricsInterceptor(ServiceMetrics* metrics, RpcLabels labels)
      : metrics_(metrics), labels_(std::move(labels)), start_(std::chrono::steady_clock::now()) {}

  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(grpc::experimental::InterceptionHookPoints::PRE_SEND_STATUS)) {
      const std::chrono::duration<double> elapsed = std::chrono::steady_clock::now() - start_;
      metrics_->CountRpcHandled(labels_, RpcCodeLabel(static_cast<int>(methods->GetSendStatus().error_code())),
                                elapsed.count());
    }
    methods->Proceed();
  }

 private:
  ServiceMetrics* const metrics_;
  const RpcLabels labels_;
  const std::chrono::steady_clock::time_point start_;
};

}  // namespace

RpcName RpcNameOf(std::string_view full_method) {
  absl::string_view name(full_method.data(), full_method.size());
  if (absl::ConsumePrefix(&name, "/hotfire.v1.SessionService/")) {
    // The service's methods from its descriptor (session_service.proto, linked in hotfire::proto).
    const google::protobuf::ServiceDescriptor* service =
        google::protobuf::DescriptorPool::generated_pool()->FindServiceByName("hotfire.v1.SessionService");
    if (service != nullptr && service->FindMethodByName(std::string(name)) != nullptr) {
      return {"hotfire.v1.SessionService", std::string(name)};
    }
    return {"other", "other"};
  }
  if (full_method == "/grpc.health.v1.Health/Check") return {"grpc.health.v1.Health", "Check"};
  if (full_method == "/grpc.health.v1.Health/Watch") return {"grpc.health.v1.Health", "Watch"};
  for (const char* reflection : {"grpc.reflection.v1alpha.ServerReflection", "grpc.reflection.v1.ServerReflection"}) {
    if (full_method == std::string("/") + reflection + "/ServerReflectionInfo") {
      return {reflection, "ServerReflectionInfo"};
    }
  }
  return {"other", "other"};
}

std::string_view RpcTypeLabel(grpc::experimental::ServerRpcInfo::Type type) {
  using Type = grpc::experimental::ServerRpcInfo::Type;
  switch (type) {
    case Type::UNARY:
      return "unary";
    case Type::CLIENT_STREAMING:
      return "client_stream";
    case Type::SERVER_STREAMING:
      return "server_stream";
    case Type::BIDI_STREAMING:
      return "bidi_stream";
  }
  return "unary";
}

std::string_view RpcCodeLabel(int code) {
  return code >= 0 && code < static_cast<int>(kCodeNames.size()) ? kCodeNames[code] : "UNKNOWN";
}

grpc::experimental::Interceptor* GrpcMetricsInterceptorFactory::CreateServerInterceptor(
    grpc::experimental::ServerRpcInfo* info) {
  if (info->method() != nullptr && info->method() == kSelfCountedMethod) return nullptr;  // counts itself
  RpcName name = RpcNameOf(info->method() == nullptr ? "" : info->method());
  RpcLabels labels{std::move(name.service), std::move(name.method), std::string(RpcTypeLabel(info->type()))};
  metrics_->CountRpcStarted(labels);
  return new MetricsInterceptor(metrics_, std::move(labels));
}

}  // namespace hotfire::metrics
