#include "hotfire/eval/aggregate.h"

#include <algorithm>
#include <limits>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace hotfire::eval {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kNanosPerHour = 3600.0 * kNanosPerSecond;

}  // namespace

absl::StatusOr<SkabAggregate> AggregateSkab(const std::vector<RunScore>& runs) {
  SkabAggregate total;
  for (size_t i = 0; i < runs.size(); ++i) {
    total.pointwise += runs[i].pointwise;
    if (absl::Status s = AccumulateNab(runs[i].nab, &total.nab); !s.ok()) {
      return absl::InvalidArgumentError(absl::StrCat("runs[", i, "]: ", s.message()));
    }
    if (absl::Status s = AccumulateNab(runs[i].nab_edges, &total.nab_edges); !s.ok()) {
      return absl::InvalidArgumentError(absl::StrCat("runs[", i, "] (edges): ", s.message()));
    }
    ++total.runs;
  }
  return total;
}

DetectionSummary SummarizeDetections(const std::vector<RunScore>& runs) {
  DetectionSummary s;
  double delay_sum = 0.0;
  double delay_max = kNaN;
  for (const RunScore& run : runs) {
    ++s.runs;
    for (const FaultResult& f : run.faults) {
      ++s.faults;
      if (!f.detected) continue;
      ++s.faults_detected;
      if (f.detected_by_open_episode) ++s.faults_detected_by_open_episode;
      delay_sum += f.DelaySeconds();
      delay_max = s.faults_detected == 1 ? f.DelaySeconds() : std::max(delay_max, f.DelaySeconds());
    }
    s.false_alarms += run.false_alarms;
    s.nuisance_alarms += run.nuisance_alarms;
    s.transient_alarms += run.transient_alarms;
    s.fault_free_ns += run.fault_free_ns;
    s.nuisance_ns += run.nuisance_ns;
  }
  s.probability_of_detection =
      s.faults == 0 ? kNaN : static_cast<double>(s.faults_detected) / static_cast<double>(s.faults);
  s.mean_delay_s = s.faults_detected == 0 ? kNaN : delay_sum / static_cast<double>(s.faults_detected);
  s.max_delay_s = delay_max;
  s.false_alarms_per_hour =
      s.fault_free_ns == 0 ? kNaN
                           : static_cast<double>(s.false_alarms) / (static_cast<double>(s.fault_free_ns) / kNanosPerHour);
  return s;
}

}  // namespace hotfire::eval
