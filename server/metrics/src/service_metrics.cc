#include "hotfire/detector_kind.h"
#include "hotfire/metrics/service_metrics.h"

#include <string>
#include <utility>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "hotfire/metrics/nis_window.h"

namespace hotfire::metrics {
namespace {

using prometheus::Histogram;

// Batch processing, s: 10 us (a small batch) to 1 s (a 10 000-sample batch on a loaded machine).
Histogram::BucketBoundaries BatchSecondsBuckets() {
  return {1e-5, 2.5e-5, 5e-5, 1e-4, 2.5e-4, 5e-4, 1e-3, 2.5e-3, 5e-3, 1e-2, 2.5e-2, 5e-2, 0.1, 0.25, 0.5, 1};
}

// RPC durations, s: client_golang's default buckets (5 ms to 10 s, what go-grpc-prometheus and
// the dashboards built on it expect), then minutes to an hour for the streams, which last a run.
Histogram::BucketBoundaries RpcSecondsBuckets() {
  return {0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 60, 300, 1800, 3600};
}

// The windowed NIS mean (1 for a consistent filter): decades around 1.
Histogram::BucketBoundaries NisMeanBuckets() { return {0.1, 0.3, 0.5, 0.8, 1.25, 2, 3, 5, 10, 30, 100, 1e3, 1e4}; }

// "REASON_UNKNOWN_CHANNEL" -> "unknown_channel"; "SESSION_STATE_EXPIRED" -> "expired".
std::string EnumLabel(const std::string& name, absl::string_view prefix) {
  absl::string_view rest(name);
  absl::ConsumePrefix(&rest, prefix);
  return absl::AsciiStrToLower(rest);
}

class SessionMetrics final : public server::SessionObserver {
 public:
  SessionMetrics(ServiceMetrics* metrics, std::string tenant, std::span<const std::string> kinds)
      : metrics_(metrics), tenant_(std::move(tenant)), children_(&metrics->Tenant(tenant_)) {
    const MetricsOptions& options = metrics->options();
    for (const std::string& kind : kinds) {
      Detector& d = detectors_.emplace_back(Detector{&metrics->Kind(tenant_, kind), -1, false, false, false, false,
                                                     false, NisWindow(options.nis_window_samples,
                                                                      options.nis_probability, options.nis_tolerance)});
      (void)d;
    }
    children_->created->Increment();
    children_->open->Increment();
  }

  ~SessionMetrics() override {
    if (!closed_) Withdraw();  // a session destroyed without a close (tests)
  }

  void OnBatch(const server::BatchObservation& batch) override {
    if (batch.duplicate_samples > 0) children_->samples_duplicate->Increment(static_cast<double>(batch.duplicate_samples));
    if (batch.samples_accepted == 0) return;  // all resent: nothing was processed
    children_->samples_accepted->Increment(static_cast<double>(batch.samples_accepted));
    children_->batches_processed->Increment();
    children_->batch_seconds->Observe(batch.processing_seconds);
    const size_t n = std::min(batch.detectors.size(), detectors_.size());
    for (size_t i = 0; i < n; ++i) {
      const server::DetectorBatchObservation& o = batch.detectors[i];
      Detector& d = detectors_[i];
      const ServiceMetrics::KindChildren& k = *d.children;
      if (o.alarms_raised > 0) k.alarms_raised->Increment(o.alarms_raised);
      for (int f = 1; f < kInputFaultCount; ++f) {
        if (o.invalid_inputs[f] > 0) k.invalid_inputs[f]->Increment(static_cast<double>(o.invalid_inputs[f]));
      }
      const int state = static_cast<int>(o.last_state);
      if (state != d.state) {
        if (d.state >= 0) k.detectors[d.state]->Decrement();
        if (state >= 0 && state < kDetectorStateCount) k.detectors[state]->Increment();
        d.state = state;
      }
      Set(k.delta_at_floor, &d.at_floor, o.delta_at_floor);
      Set(k.delta_zero, &d.delta_zero, o.delta_zero);
      if (k.covariance_at_bound != nullptr) Set(k.covariance_at_bound, &d.covariance_at_bound, o.covariance_at_bound);
      if (k.nis_above != nullptr && o.nis_samples > 0) {
        d.nis.Add(o.nis_sum, o.nis_samples);
        const NisWindow::Verdict verdict = d.nis.verdict();
        if (verdict != NisWindow::Verdict::kNotEnoughSamples) k.nis_window_mean->Observe(d.nis.mean());
        Set(k.nis_above, &d.nis_above, verdict == NisWindow::Verdict::kAbove);
        Set(k.nis_below, &d.nis_below, verdict == NisWindow::Verdict::kBelow);
      }
    }
  }

  void OnBatchRejected(v1::BatchRejected::Reason reason, int64_t samples) override {
    const std::string label = EnumLabel(v1::BatchRejected::Reason_Name(reason), "REASON_");
    metrics_->batches_rejected_family().Add({{"tenant", tenant_}, {"reason", label}}).Increment();
    if (samples > 0) {
      metrics_->samples_rejected_family().Add({{"tenant", tenant_}, {"reason", label}}).Increment(
          static_cast<double>(samples));
    }
  }

  void OnAttach(bool resume) override { (resume ? children_->attaches_resume : children_->attaches_first)->Increment(); }

  void OnClose(v1::SessionState state) override {
    closed_ = true;
    Withdraw();
    metrics_->closed_family()
        .Add({{"tenant", tenant_}, {"state", EnumLabel(v1::SessionState_Name(state), "SESSION_STATE_")}})
        .Increment();
  }

 private:
  struct Detector {
    const ServiceMetrics::KindChildren* children;
    int state;  // DetectorState counted in children->detectors, -1: none yet
    bool at_floor, delta_zero, covariance_at_bound, nis_above, nis_below;
    NisWindow nis;
  };

  // A 0/1 contribution to a gauge summed over sessions.
  static void Set(prometheus::Gauge* gauge, bool* current, bool now) {
    if (*current == now) return;
    now ? gauge->Increment() : gauge->Decrement();
    *current = now;
  }

  // Takes this session's contributions back from the summed gauges.
  void Withdraw() {
    children_->open->Decrement();
    for (Detector& d : detectors_) {
      const ServiceMetrics::KindChildren& k = *d.children;
      if (d.state >= 0) k.detectors[d.state]->Decrement();
      d.state = -1;
      Set(k.delta_at_floor, &d.at_floor, false);
      Set(k.delta_zero, &d.delta_zero, false);
      if (k.covariance_at_bound != nullptr) Set(k.covariance_at_bound, &d.covariance_at_bound, false);
      if (k.nis_above != nullptr) {
        Set(k.nis_above, &d.nis_above, false);
        Set(k.nis_below, &d.nis_below, false);
      }
    }
  }

  ServiceMetrics* const metrics_;
  const std::string tenant_;
  const ServiceMetrics::TenantChildren* const children_;
  std::vector<Detector> detectors_;
  bool closed_ = false;
};

}  // namespace

ServiceMetrics::ServiceMetrics(MetricsOptions options)
    : options_(options), registry_(std::make_shared<prometheus::Registry>()) {
  prometheus::Registry& r = *registry_;
  using prometheus::BuildCounter;
  using prometheus::BuildGauge;
  using prometheus::BuildHistogram;
  sessions_created_ = &BuildCounter().Name("hotfire_sessions_created_total").Help("Sessions created, by tenant").Register(r);
  sessions_closed_ = &BuildCounter()
                          .Name("hotfire_sessions_closed_total")
                          .Help("Sessions ended, by tenant and final state (closed, expired, abandoned)")
                          .Register(r);
  sessions_open_ = &BuildGauge().Name("hotfire_sessions_open").Help("Sessions open now, by tenant").Register(r);
  samples_accepted_ = &BuildCounter()
                           .Name("hotfire_samples_accepted_total")
                           .Help("Samples the detectors processed (new samples of accepted batches)")
                           .Register(r);
  samples_duplicate_ = &BuildCounter()
                            .Name("hotfire_samples_duplicate_total")
                            .Help("Resent samples skipped because they were processed before (resumes)")
                            .Register(r);
  samples_rejected_ = &BuildCounter()
                           .Name("hotfire_samples_rejected_total")
                           .Help("Samples in rejected batches, by reason (BatchRejected.Reason)")
                           .Register(r);
  batches_processed_ = &BuildCounter()
                            .Name("hotfire_batches_processed_total")
                            .Help("Batches whose samples the detectors processed")
                            .Register(r);
  batches_rejected_ =
      &BuildCounter().Name("hotfire_batches_rejected_total").Help("Batches rejected, by reason").Register(r);
  batch_seconds_ = &BuildHistogram()
                        .Name("hotfire_batch_processing_seconds")
                        .Help("Wall time to process one accepted batch (detectors, buffers, responses queued)")
                        .Register(r);
  attaches_ = &BuildCounter()
                   .Name("hotfire_stream_attaches_total")
                   .Help("Bench streams attached, kind first or resume (the session had a stream before)")
                   .Register(r);
  alarms_raised_ =
      &BuildCounter().Name("hotfire_alarms_raised_total").Help("Alarm episodes raised, by detector kind").Register(r);
  invalid_inputs_ = &BuildCounter()
                         .Name("hotfire_detector_invalid_inputs_total")
                         .Help("Detector-samples whose inputs were unusable, by detector kind and fault")
                         .Register(r);
  detectors_ = &BuildGauge()
                    .Name("hotfire_detectors")
                    .Help("Detectors of open sessions by state on their latest batch (warming_up, calibrating, "
                          "monitoring, disarmed, input_invalid)")
                    .Register(r);
  delta_at_floor_ = &BuildGauge()
                         .Name("hotfire_detectors_delta_at_floor")
                         .Help("Detectors whose latest delta was raised to its configured floor")
                         .Register(r);
  delta_zero_ = &BuildGauge()
                     .Name("hotfire_detectors_delta_zero")
                     .Help("Detectors whose latest delta is 0 (any residual then accumulates)")
                     .Register(r);
  nis_out_of_bounds_ = &BuildGauge()
                            .Name("hotfire_detectors_nis_out_of_bounds")
                            .Help("EKF detectors whose windowed mean NIS is outside its widened chi-square bounds "
                                  "(bound high: diverging; low: noise settings too pessimistic)")
                            .Register(r);
  nis_window_mean_ = &BuildHistogram()
                          .Name("hotfire_ekf_nis_window_mean")
                          .Help("The EKF's NIS averaged over the window, observed once per batch (1: consistent)")
                          .Register(r);
  covariance_at_bound_ = &BuildGauge()
                              .Name("hotfire_detectors_covariance_at_bound")
                              .Help("RLS detectors whose covariance is clamped at max_covariance (wind-up)")
                              .Register(r);
  // The RPC series under go-grpc-prometheus's names, which stock gRPC dashboards query.
  rpcs_started_ = &BuildCounter()
                       .Name("grpc_server_started_total")
                       .Help("Total number of RPCs started on the server.")
                       .Register(r);
  rpcs_handled_ = &BuildCounter()
                       .Name("grpc_server_handled_total")
                       .Help("Total number of RPCs completed on the server, regardless of success or failure "
                             "(streams: when they end).")
                       .Register(r);
  rpc_seconds_ = &BuildHistogram()
                      .Name("grpc_server_handling_seconds")
                      .Help("Histogram of response latency (seconds) of gRPC that had been application-level "
                            "handled by the server (streams: their lifetimes).")
                      .Register(r);
}

ServiceMetrics::~ServiceMetrics() = default;

const ServiceMetrics::TenantChildren& ServiceMetrics::Tenant(const std::string& tenant) {
  absl::MutexLock lock(&mu_);
  std::unique_ptr<TenantChildren>& c = tenants_[tenant];
  if (c == nullptr) {
    const prometheus::Labels t{{"tenant", tenant}};
    c = std::make_unique<TenantChildren>(TenantChildren{
        &sessions_created_->Add(t), &sessions_open_->Add(t), &samples_accepted_->Add(t), &samples_duplicate_->Add(t),
        &batches_processed_->Add(t), &batch_seconds_->Add(t, BatchSecondsBuckets()),
        &attaches_->Add({{"tenant", tenant}, {"kind", "first"}}),
        &attaches_->Add({{"tenant", tenant}, {"kind", "resume"}})});
  }
  return *c;
}

const ServiceMetrics::KindChildren& ServiceMetrics::Kind(const std::string& tenant, const std::string& kind) {
  absl::MutexLock lock(&mu_);
  std::unique_ptr<KindChildren>& c = kinds_[absl::StrCat(tenant, std::string(1, '\0'), kind)];
  if (c == nullptr) {
    const prometheus::Labels tk{{"tenant", tenant}, {"detector_kind", kind}};
    c = std::make_unique<KindChildren>();
    c->alarms_raised = &alarms_raised_->Add(tk);
    c->invalid_inputs[0] = nullptr;
    for (int f = 1; f < kInputFaultCount; ++f) {
      prometheus::Labels l = tk;
      l["fault"] = std::string(InputFaultName(static_cast<InputFault>(f)));
      c->invalid_inputs[f] = &invalid_inputs_->Add(l);
    }
    for (int s = 0; s < kDetectorStateCount; ++s) {
      prometheus::Labels l = tk;
      l["state"] = std::string(DetectorStateName(static_cast<DetectorState>(s)));
      c->detectors[s] = &detectors_->Add(l);
    }
    c->delta_at_floor = &delta_at_floor_->Add(tk);
    c->delta_zero = &delta_zero_->Add(tk);
    c->nis_above = c->nis_below = nullptr;
    c->nis_window_mean = nullptr;
    c->covariance_at_bound = nullptr;
    if (kind == DetectorKindName(DetectorKind::kEkf)) {
      prometheus::Labels high = tk, low = tk;
      high["bound"] = "high";
      low["bound"] = "low";
      c->nis_above = &nis_out_of_bounds_->Add(high);
      c->nis_below = &nis_out_of_bounds_->Add(low);
      c->nis_window_mean = &nis_window_mean_->Add({{"tenant", tenant}}, NisMeanBuckets());
    }
    if (kind == DetectorKindName(DetectorKind::kRls)) c->covariance_at_bound = &covariance_at_bound_->Add(tk);
  }
  return *c;
}

std::unique_ptr<server::SessionObserver> ServiceMetrics::ForSession(const std::string& tenant,
                                                                    std::span<const std::string> detector_kinds) {
  return std::make_unique<SessionMetrics>(this, tenant, detector_kinds);
}

void ServiceMetrics::CountRpcStarted(const RpcLabels& rpc) {
  rpcs_started_->Add({{"grpc_service", rpc.service}, {"grpc_method", rpc.method}, {"grpc_type", rpc.type}})
      .Increment();
}

void ServiceMetrics::CountRpcHandled(const RpcLabels& rpc, std::string_view code, double seconds) {
  const prometheus::Labels labels{{"grpc_service", rpc.service}, {"grpc_method", rpc.method}, {"grpc_type", rpc.type}};
  prometheus::Labels with_code = labels;
  with_code.emplace("grpc_code", std::string(code));
  rpcs_handled_->Add(with_code).Increment();
  rpc_seconds_->Add(labels, RpcSecondsBuckets()).Observe(seconds);
}

}  // namespace hotfire::metrics
