// Labelled intervals of a run: where the faults and the commanded transients are.
//
// The simulator writes them with a reference run, people write them for real recordings, and the
// evaluation scores alarm episodes against them. Times are int64 nanoseconds on the recording's
// clock; an interval is [start_ns, end_ns] inclusive of both ends. Plain value types.
#ifndef HOTFIRE_LABELS_H_
#define HOTFIRE_LABELS_H_

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace hotfire {

enum class LabelKind : uint8_t {
  kFault = 0,               // an abnormal event to detect (a leak, from its onset to its end)
  kCommandedTransient = 1,  // start-up, set-point change, stop: alarms here are reported apart
  kNuisance = 2,            // not a fault (a sensor-noise burst): alarms here are false alarms, reported apart
};

std::string_view LabelKindName(LabelKind kind);  // "fault", "commanded_transient"

struct LabelInterval {
  int64_t start_ns = 0;
  int64_t end_ns = 0;
  LabelKind kind = LabelKind::kFault;
  std::string name;  // e.g. "leak", "start-up", "stop"
};

using Labels = std::vector<LabelInterval>;

}  // namespace hotfire

#endif  // HOTFIRE_LABELS_H_
