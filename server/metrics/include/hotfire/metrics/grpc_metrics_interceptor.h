// GrpcMetricsInterceptorFactory: counts and times every RPC of the server into ServiceMetrics
// under the names stock gRPC dashboards query (go-grpc-prometheus's, which grpc-ecosystem's
// Grafana dashboards and most alert examples use):
//
//   grpc_server_started_total{grpc_service, grpc_method, grpc_type}            at the RPC's start
//   grpc_server_handled_total{grpc_service, grpc_method, grpc_type, grpc_code} when its status is sent
//   grpc_server_handling_seconds{grpc_service, grpc_method, grpc_type}         start to status, s
//
// as a gRPC server interceptor, so that no handler or reactor has to count, except one:
// StreamSamples is not intercepted (the factory returns no interceptor for it, kSelfCountedMethod)
// and its reactor reports the same three series itself (ServiceOptions::stream_rpc_started /
// stream_rpc_finished, wired in hotfired_main.cc). An interceptor on a call runs on every read
// and write of it, and on the bench stream that was about one and a half thread switches more
// per batch (perf sched, docs/service-performance.md, fifth round). For StreamSamples and
// WatchSession the handled count and the time are at the end of the stream: their non-OK codes
// are the stream errors, and their durations are the streams' lifetimes.
//
// Labels are bounded: grpc_service and grpc_method are those the server serves
// (hotfire.v1.SessionService's methods from its descriptor, grpc.health.v1.Health's, server
// reflection's); anything else a client sends is service "other", method "other". grpc_type is
// unary, client_stream, server_stream or bidi_stream; grpc_code the canonical code name ("OK").
// Thread-safe.
#ifndef HOTFIRE_METRICS_GRPC_METRICS_INTERCEPTOR_H_
#define HOTFIRE_METRICS_GRPC_METRICS_INTERCEPTOR_H_

#include <string>
#include <string_view>

#include "grpcpp/support/server_interceptor.h"
#include "hotfire/metrics/service_metrics.h"

namespace hotfire::metrics {

// "/hotfire.v1.SessionService/CreateSession" -> {"hotfire.v1.SessionService", "CreateSession"};
// a method the server does not serve -> {"other", "other"}.
struct RpcName {
  std::string service;
  std::string method;
};
RpcName RpcNameOf(std::string_view full_method);

// The method whose reactor counts itself instead of being intercepted.
inline constexpr std::string_view kSelfCountedMethod = "/hotfire.v1.SessionService/StreamSamples";

// go-grpc-prometheus's grpc_type values.
std::string_view RpcTypeLabel(grpc::experimental::ServerRpcInfo::Type type);

// The canonical name of a gRPC status code ("OK", "ABORTED"); "UNKNOWN" outside 0..16.
std::string_view RpcCodeLabel(int code);

class GrpcMetricsInterceptorFactory final : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  explicit GrpcMetricsInterceptorFactory(ServiceMetrics* metrics) : metrics_(metrics) {}
  grpc::experimental::Interceptor* CreateServerInterceptor(grpc::experimental::ServerRpcInfo* info) override;

 private:
  ServiceMetrics* const metrics_;
};

}  // namespace hotfire::metrics

#endif  // HOTFIRE_METRICS_GRPC_METRICS_INTERCEPTOR_H_
