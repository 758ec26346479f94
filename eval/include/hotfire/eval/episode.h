// An alarm episode as scoring sees it: the span of one detector's alarm, whatever its direction.
//
// start_ns is the time of the episode's first flagged sample, end_ns of its last (inclusive), on
// the recording's clock in int64 nanoseconds; start_ns <= end_ns. The command-line tool builds
// these from formats::AlarmEpisode, one detector at a time. Plain value type.
#ifndef HOTFIRE_EVAL_EPISODE_H_
#define HOTFIRE_EVAL_EPISODE_H_

#include <cstdint>

namespace hotfire::eval {

struct Episode {
  int64_t start_ns = 0;
  int64_t end_ns = 0;

  friend bool operator==(const Episode&, const Episode&) = default;
};

}  // namespace hotfire::eval

#endif  // HOTFIRE_EVAL_EPISODE_H_
