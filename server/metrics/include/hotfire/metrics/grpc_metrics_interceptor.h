// GrpcMetricsInterceptorFactory: counts every finished RPC of the server by method and status
// code into ServiceMetrics (hotfire_grpc_server_handled_total), as a gRPC server interceptor, so
// that no handler or reactor has to count. For StreamSamples and WatchSession the count is at the
// end of the stream: its non-OK codes are the stream errors.
//
// Methods are bounded: the short names of hotfire.v1.SessionService, grpc.health.v1.Health and
// server reflection; anything else is counted as "other". Thread-safe.
#ifndef HOTFIRE_METRICS_GRPC_METRICS_INTERCEPTOR_H_
#define HOTFIRE_METRICS_GRPC_METRICS_INTERCEPTOR_H_

#include <string>
#include <string_view>

#include "grpcpp/support/server_interceptor.h"
#include "hotfire/metrics/service_metrics.h"

namespace hotfire::metrics {

// "/hotfire.v1.SessionService/CreateSession" -> "CreateSession"; an unknown method -> "other".
std::string MethodLabel(std::string_view full_method);

class GrpcMetricsInterceptorFactory final : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  explicit GrpcMetricsInterceptorFactory(ServiceMetrics* metrics) : metrics_(metrics) {}
  grpc::experimental::Interceptor* CreateServerInterceptor(grpc::experimental::ServerRpcInfo* info) override;

 private:
  ServiceMetrics* const metrics_;
};

}  // namespace hotfire::metrics

#endif  // HOTFIRE_METRICS_GRPC_METRICS_INTERCEPTOR_H_
