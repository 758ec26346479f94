// Internal to hotfire::eval: inclusive time intervals and the sweeps the scorers share.
// Times are int64 nanoseconds. Plain value types and pure functions.
#ifndef HOTFIRE_EVAL_SRC_INTERVALS_H_
#define HOTFIRE_EVAL_SRC_INTERVALS_H_

#include <algorithm>
#include <cstdint>
#include <vector>

namespace hotfire::eval::internal {

struct Interval {
  int64_t start_ns;
  int64_t end_ns;  // inclusive
  bool Contains(int64_t t) const { return start_ns <= t && t <= end_ns; }
};

// Sorted, disjoint intervals covering the same instants as `intervals`.
inline std::vector<Interval> MergeIntervals(std::vector<Interval> intervals) {
  std::sort(intervals.begin(), intervals.end(),
            [](const Interval& a, const Interval& b) { return a.start_ns < b.start_ns; });
  std::vector<Interval> merged;
  for (const Interval& i : intervals) {
    if (!merged.empty() && i.start_ns <= merged.back().end_ns) {
      merged.back().end_ns = std::max(merged.back().end_ns, i.end_ns);
    } else {
      merged.push_back(i);
    }
  }
  return merged;
}

// Walks time forward through sorted, disjoint intervals: Contains(t) for non-decreasing t, so a
// sweep over n samples and m intervals costs O(n + m).
class IntervalCursor {
 public:
  explicit IntervalCursor(const std::vector<Interval>& intervals) : intervals_(intervals) {}
  bool Contains(int64_t t) {
    while (next_ < intervals_.size() && intervals_[next_].end_ns < t) ++next_;
    return next_ < intervals_.size() && intervals_[next_].start_ns <= t;
  }

 private:
  const std::vector<Interval>& intervals_;
  size_t next_ = 0;
};

inline bool AnyContains(const std::vector<Interval>& intervals, int64_t t) {
  return std::any_of(intervals.begin(), intervals.end(), [t](const Interval& i) { return i.Contains(t); });
}

}  // namespace hotfire::eval::internal

#endif  // HOTFIRE_EVAL_SRC_INTERVALS_H_
