#include "hotfire/metrics/stream_activity_collector.h"

#include <cmath>
#include <map>
#include <string>
#include <utility>

namespace hotfire::metrics {

bool StreamStalled(const server::Session::StreamActivity& activity, absl::Time now, absl::Duration stall_after) {
  return activity.open && activity.attached && now - activity.last_activity > stall_after;
}

bool RateOff(const server::Session::StreamActivity& activity, double tolerance) {
  if (!activity.open || activity.samples_processed < 2 || activity.last_t_ns <= activity.first_t_ns ||
      !(activity.declared_rate_hz > 0)) {
    return false;
  }
  const double observed = static_cast<double>(activity.samples_processed - 1) * 1e9 /
                          static_cast<double>(activity.last_t_ns - activity.first_t_ns);
  return std::abs(observed / activity.declared_rate_hz - 1.0) > tolerance;
}

StreamActivityCollector::StreamActivityCollector(const server::SessionRegistry* registry,
                                                 StreamActivityOptions options, std::function<absl::Time()> clock)
    : registry_(registry), options_(options), clock_(std::move(clock)) {}

std::vector<prometheus::MetricFamily> StreamActivityCollector::Collect() const {
  const absl::Time now = clock_();
  std::map<std::string, std::pair<int, int>> by_tenant;  // stalled, off rate; sorted for stable output
  registry_->ForEach([&](const std::shared_ptr<server::Session>& session) {
    const server::Session::StreamActivity activity = session->Activity();
    std::pair<int, int>& counts = by_tenant[session->tenant()];
    counts.first += StreamStalled(activity, now, options_.stall_after);
    counts.second += RateOff(activity, options_.rate_tolerance);
  });
  prometheus::MetricFamily stalled{"hotfire_streams_stalled",
                                   "Open sessions whose attached stream sent nothing for longer than the stall "
                                   "threshold (hotfired --metrics_stall_after_s)",
                                   prometheus::MetricType::Gauge,
                                   {}};
  prometheus::MetricFamily off_rate{"hotfire_sessions_off_rate",
                                    "Open sessions whose observed sample rate is off the declared sample_rate_hz "
                                    "by more than the tolerance (hotfired --metrics_rate_tolerance)",
                                    prometheus::MetricType::Gauge,
                                    {}};
  for (const auto& [tenant, counts] : by_tenant) {
    prometheus::ClientMetric s;
    s.label = {{"tenant", tenant}};
    s.gauge.value = counts.first;
    stalled.metric.push_back(s);
    prometheus::ClientMetric o;
    o.label = {{"tenant", tenant}};
    o.gauge.value = counts.second;
    off_rate.metric.push_back(o);
  }
  std::vector<prometheus::MetricFamily> families;
  families.push_back(std::move(stalled));
  families.push_back(std::move(off_rate));
  return families;
}

}  // namespace hotfire::metrics
