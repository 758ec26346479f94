// StreamActivityCollector: per tenant, how many open sessions have a stalled stream and how many
// stream at a rate off their declared one, judged when Prometheus scrapes (a Collectable walks
// the session registry; nothing runs between scrapes).
//
// Stalled: the session is open, a stream is attached, and it has sent nothing (no batch, no
// control) for longer than `stall_after`. Off rate: the observed rate, (samples - 1) / (last t_ns
// - first t_ns) over the run's processed samples, differs from the configuration's
// sample_rate_hz by more than `rate_tolerance` (relative); judged from 2 samples on.
//
// Series: hotfire_streams_stalled{tenant}, hotfire_sessions_off_rate{tenant}; a tenant appears
// once it has a session in the registry. Thread-safe (the registry and sessions lock).
#ifndef HOTFIRE_METRICS_STREAM_ACTIVITY_COLLECTOR_H_
#define HOTFIRE_METRICS_STREAM_ACTIVITY_COLLECTOR_H_

#include <functional>
#include <vector>

#include "absl/time/time.h"
#include "hotfire/server/session.h"
#include "hotfire/server/session_registry.h"
#include "prometheus/collectable.h"
#include "prometheus/metric_family.h"

namespace hotfire::metrics {

struct StreamActivityOptions {
  absl::Duration stall_after = absl::Seconds(10);
  double rate_tolerance = 0.05;
};

// The two judgements, for one session's activity at `now` (exposed for tests).
bool StreamStalled(const server::Session::StreamActivity& activity, absl::Time now, absl::Duration stall_after);
bool RateOff(const server::Session::StreamActivity& activity, double tolerance);

class StreamActivityCollector final : public prometheus::Collectable {
 public:
  // `registry` outlives this. `clock` gives now (absl::Now by default).
  StreamActivityCollector(const server::SessionRegistry* registry, StreamActivityOptions options,
                          std::function<absl::Time()> clock = absl::Now);
  std::vector<prometheus::MetricFamily> Collect() const override;

 private:
  const server::SessionRegistry* const registry_;
  const StreamActivityOptions options_;
  const std::function<absl::Time()> clock_;
};

}  // namespace hotfire::metrics

#endif  // HOTFIRE_METRICS_STREAM_ACTIVITY_COLLECTOR_H_
