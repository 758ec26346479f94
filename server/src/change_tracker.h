// ChangeTracker: finds the samples where a detector's flags (FlagBit bits) or state differ from
// the previous processed sample's, for OUTPUT_MODE_CHANGES and for watchers. The first sample
// ever counts as a change from "none" for every detector.
//
// Value type; not thread-safe (the session's mutex guards it).
#ifndef HOTFIRE_SERVER_SRC_CHANGE_TRACKER_H_
#define HOTFIRE_SERVER_SRC_CHANGE_TRACKER_H_

#include <cstdint>
#include <span>
#include <vector>

#include "hotfire/detector_output.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::server {

class ChangeTracker {
 public:
  explicit ChangeTracker(int detectors);

  // Forgets the previous sample: the next one is a change for every detector.
  void Reset();
  // Takes `previous` as the previous sample (detectors values).
  void Seed(std::span<const DetectorOutput> previous);
  // Compares `row` with the previous sample, appends one DetectorChange per detector that
  // differs to `out` (nullptr: only remembers `row`).
  void Step(int64_t sequence, int64_t t_ns, std::span<const DetectorOutput> row, v1::DetectorChanges* out);

 private:
  bool have_previous_ = false;
  std::vector<uint32_t> flags_;
  std::vector<v1::DetectorStateProto> states_;
};

}  // namespace hotfire::server

#endif  // HOTFIRE_SERVER_SRC_CHANGE_TRACKER_H_
