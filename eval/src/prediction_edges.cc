#include "hotfire/eval/prediction_edges.h"

#include <cstdint>
#include <vector>

#include "intervals.h"

namespace hotfire::eval {

std::vector<int64_t> PredictionEdgeTimes(const std::vector<int64_t>& sample_times_ns,
                                         const std::vector<Episode>& episodes, int64_t scored_from_ns) {
  std::vector<internal::Interval> spans;
  spans.reserve(episodes.size());
  for (const Episode& e : episodes) spans.push_back({e.start_ns, e.end_ns});
  const std::vector<internal::Interval> predicted = internal::MergeIntervals(std::move(spans));
  internal::IntervalCursor in_predicted(predicted);
  std::vector<int64_t> edges;
  bool have_previous = false;
  bool previous = false;
  for (int64_t t : sample_times_ns) {
    if (t < scored_from_ns) continue;
    const bool y = in_predicted.Contains(t);
    if (have_previous && y != previous) edges.push_back(t);
    previous = y;
    have_previous = true;
  }
  return edges;
}

}  // namespace hotfire::eval
