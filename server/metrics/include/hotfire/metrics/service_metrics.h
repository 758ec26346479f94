// ServiceMetrics: hotfired's Prometheus series for the service and for detector health.
//
// Holds the prometheus::Registry (expose it with prometheus::Exposer) and every metric family,
// created once in the constructor. It is the registry's SessionObserverFactory: each session gets
// a SessionMetrics observer that looks its labelled children up once, at creation, and updates
// them once per batch (session_observer.h) - never a Prometheus call per sample.
//
// Labels stay bounded: tenant (from the tenants file), detector_kind (5 values), state, reason,
// fault, method and code (enumerations). No session or run id.
//
// Gauges that count detectors ("how many detectors are warming up now") are sums over the open
// sessions: each observer adds its detectors' current contribution and takes it back when the
// state changes or the session closes.
//
// Thread-safe.
#ifndef HOTFIRE_METRICS_SERVICE_METRICS_H_
#define HOTFIRE_METRICS_SERVICE_METRICS_H_

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "absl/container/flat_hash_map.h"
#include "absl/synchronization/mutex.h"
#include "hotfire/detector_output.h"
#include "hotfire/server/session_observer.h"
#include "prometheus/counter.h"
#include "prometheus/family.h"
#include "prometheus/gauge.h"
#include "prometheus/histogram.h"
#include "prometheus/registry.h"

namespace hotfire::metrics {

struct MetricsOptions {
  // The EKF consistency check (nis_window.h).
  int64_t nis_window_samples = 1000;
  double nis_probability = 0.999;
  double nis_tolerance = 10;
};

inline constexpr int kDetectorStateCount = 5;  // DetectorState values

// An RPC's labels as stock gRPC dashboards name them (grpc_metrics_interceptor.h).
struct RpcLabels {
  std::string service;  // grpc_service: "hotfire.v1.SessionService", "grpc.health.v1.Health", "other"
  std::string method;   // grpc_method: "CreateSession", "Check", "other"
  std::string type;     // grpc_type: "unary", "client_stream", "server_stream", "bidi_stream"
};

class ServiceMetrics final : public server::SessionObserverFactory {
 public:
  explicit ServiceMetrics(MetricsOptions options = {});
  ~ServiceMetrics() override;

  const std::shared_ptr<prometheus::Registry>& registry() const { return registry_; }
  const MetricsOptions& options() const { return options_; }

  std::unique_ptr<server::SessionObserver> ForSession(const std::string& tenant,
                                                      std::span<const std::string> detector_kinds) override;

  // An RPC started (grpc_server_started_total), and one whose status was sent after `seconds`
  // (grpc_server_handled_total with `code`, the canonical name "OK", "UNAVAILABLE"; and
  // grpc_server_handling_seconds). grpc_metrics_interceptor.h calls them.
  void CountRpcStarted(const RpcLabels& rpc);
  void CountRpcHandled(const RpcLabels& rpc, std::string_view code, double seconds);

  // The children of one (tenant, detector kind); internal to the observers.
  struct KindChildren {
    prometheus::Counter* alarms_raised;
    std::array<prometheus::Counter*, kInputFaultCount> invalid_inputs;  // [0] (none) unused
    std::array<prometheus::Gauge*, kDetectorStateCount> detectors;      // by DetectorState
    prometheus::Gauge* delta_at_floor;
    prometheus::Gauge* delta_zero;
    prometheus::Gauge* nis_above;             // EKF only, else null
    prometheus::Gauge* nis_below;
    prometheus::Histogram* nis_window_mean;
    prometheus::Gauge* covariance_at_bound;   // RLS only, else null
  };
  struct TenantChildren {
    prometheus::Counter* created;
    prometheus::Gauge* open;
    prometheus::Counter* samples_accepted;
    prometheus::Counter* samples_duplicate;
    prometheus::Counter* batches_processed;
    prometheus::Histogram* batch_seconds;
    prometheus::Counter* attaches_first;
    prometheus::Counter* attaches_resume;
  };
  const TenantChildren& Tenant(const std::string& tenant);
  const KindChildren& Kind(const std::string& tenant, const std::string& kind);
  prometheus::Family<prometheus::Counter>& closed_family() { return *sessions_closed_; }
  prometheus::Family<prometheus::Counter>& samples_rejected_family() { return *samples_rejected_; }
  prometheus::Family<prometheus::Counter>& batches_rejected_family() { return *batches_rejected_; }

 private:
  const MetricsOptions options_;
  std::shared_ptr<prometheus::Registry> registry_;

  prometheus::Family<prometheus::Counter>* sessions_created_;
  prometheus::Family<prometheus::Counter>* sessions_closed_;
  prometheus::Family<prometheus::Gauge>* sessions_open_;
  prometheus::Family<prometheus::Counter>* samples_accepted_;
  prometheus::Family<prometheus::Counter>* samples_duplicate_;
  prometheus::Family<prometheus::Counter>* samples_rejected_;
  prometheus::Family<prometheus::Counter>* batches_processed_;
  prometheus::Family<prometheus::Counter>* batches_rejected_;
  prometheus::Family<prometheus::Histogram>* batch_seconds_;
  prometheus::Family<prometheus::Counter>* attaches_;
  prometheus::Family<prometheus::Counter>* alarms_raised_;
  prometheus::Family<prometheus::Counter>* invalid_inputs_;
  prometheus::Family<prometheus::Gauge>* detectors_;
  prometheus::Family<prometheus::Gauge>* delta_at_floor_;
  prometheus::Family<prometheus::Gauge>* delta_zero_;
  prometheus::Family<prometheus::Gauge>* nis_out_of_bounds_;
  prometheus::Family<prometheus::Histogram>* nis_window_mean_;
  prometheus::Family<prometheus::Gauge>* covariance_at_bound_;
  prometheus::Family<prometheus::Counter>* rpcs_started_;
  prometheus::Family<prometheus::Counter>* rpcs_handled_;
  prometheus::Family<prometheus::Histogram>* rpc_seconds_;

  absl::Mutex mu_;  // the caches; children themselves are thread-safe
  absl::flat_hash_map<std::string, std::unique_ptr<TenantChildren>> tenants_ ABSL_GUARDED_BY(mu_);
  absl::flat_hash_map<std::string, std::unique_ptr<KindChildren>> kinds_ ABSL_GUARDED_BY(mu_);  // tenant+'\0'+kind
};

}  // namespace hotfire::metrics

#endif  // HOTFIRE_METRICS_SERVICE_METRICS_H_
