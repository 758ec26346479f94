#include "hotfire/metrics/grpc_metrics_interceptor.h"

#include <array>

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
  MetricsInterceptor(ServiceMetrics* metrics, std::string method) : metrics_(metrics), method_(std::move(method)) {}

  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(grpc::experimental::InterceptionHookPoints::PRE_SEND_STATUS)) {
      const int code = static_cast<int>(methods->GetSendStatus().error_code());
      metrics_->CountRpc(method_, code >= 0 && code < static_cast<int>(kCodeNames.size()) ? kCodeNames[code] : "UNKNOWN");
    }
    methods->Proceed();
  }

 private:
  ServiceMetrics* const metrics_;
  const std::string method_;
};

}  // namespace

std::string MethodLabel(std::string_view full_method) {
  absl::string_view name(full_method.data(), full_method.size());
  if (absl::ConsumePrefix(&name, "/hotfire.v1.SessionService/")) {
    // The service's methods from its descriptor (session_service.proto, linked in hotfire::proto).
    const google::protobuf::ServiceDescriptor* service =
        google::protobuf::DescriptorPool::generated_pool()->FindServiceByName("hotfire.v1.SessionService");
    if (service != nullptr && service->FindMethodByName(std::string(name)) != nullptr) return std::string(name);
    return "other";
  }
  if (full_method == "/grpc.health.v1.Health/Check") return "Health.Check";
  if (full_method == "/grpc.health.v1.Health/Watch") return "Health.Watch";
  if (full_method.starts_with("/grpc.reflection.")) return "ServerReflectionInfo";
  return "other";
}

grpc::experimental::Interceptor* GrpcMetricsInterceptorFactory::CreateServerInterceptor(
    grpc::experimental::ServerRpcInfo* info) {
  return new MetricsInterceptor(metrics_, MethodLabel(info->method() == nullptr ? "" : info->method()));
}

}  // namespace hotfire::metrics
