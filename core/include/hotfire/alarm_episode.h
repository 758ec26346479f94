// Turns one detector's per-sample flags in one direction into alarm episodes: a kRaised event
// when an episode starts and a kCleared event when it ends (AlarmEvent, detector_output.h).
//
// Units: times are int64 nanoseconds on the recording's clock; merge_gap_ns is a duration in ns.
//
// Rules (sample-driven, so the events do not depend on how samples were batched):
// - Not in an episode and flagged at t: append kRaised {start = end = decided = t}.
// - In an episode and flagged at t: extend it (its last flagged time becomes t); no event.
// - In an episode and not flagged at t: if t - last_flagged > merge_gap_ns, append kCleared
//   {start, end = last flagged time, decided = t}; otherwise the episode stays open (flagged runs
//   separated by at most merge_gap_ns of unflagged samples form one episode).
// - Finish(t) at the end of the run clears an open episode with decided = t.
// With merge_gap_ns = 0 an episode is cleared on its first unflagged sample.
//
// A value type; Step allocates only if `events` must grow (the caller may reserve). Not
// thread-safe: one owner steps an instance.
#ifndef HOTFIRE_ALARM_EPISODE_H_
#define HOTFIRE_ALARM_EPISODE_H_

#include <cstdint>
#include <vector>

#include "hotfire/detector_output.h"

namespace hotfire {

class EpisodeTracker {
 public:
  // detector: index into RunConfig::detectors, copied into every event. merge_gap_ns >= 0 (the
  // caller validated it as CusumConfig::episode_merge_gap_ns).
  EpisodeTracker(int detector, FlagDirection direction, int64_t merge_gap_ns);

  // One call per decided sample (the caller skips invalid-input samples entirely), with
  // increasing t_ns. Appends at most one event to *events. Inline: it runs twice per sample of
  // every detector, and mostly does nothing.
  void Step(int64_t t_ns, bool flagged, std::vector<AlarmEvent>* events) {
    if (flagged) {
      if (!in_episode_) Raise(t_ns, events);
      last_flagged_ns_ = t_ns;
      return;
    }
    // Compared as a difference so that a gap near INT64_MAX cannot overflow t + gap.
    if (in_episode_ && t_ns - last_flagged_ns_ > merge_gap_ns_) Clear(t_ns, events);
  }

  // End of the run: an open episode is cleared with decided_ns = t_ns (end = last flagged t).
  void Finish(int64_t t_ns, std::vector<AlarmEvent>* events);

  bool in_episode() const { return in_episode_; }
  int detector() const { return detector_; }
  FlagDirection direction() const { return direction_; }

 private:
  void Raise(int64_t t_ns, std::vector<AlarmEvent>* events);
  void Clear(int64_t decided_ns, std::vector<AlarmEvent>* events);

  int detector_;
  FlagDirection direction_;
  int64_t merge_gap_ns_;
  bool in_episode_ = false;
  int64_t start_ns_ = 0;
  int64_t last_flagged_ns_ = 0;
};

}  // namespace hotfire

#endif  // HOTFIRE_ALARM_EPISODE_H_
