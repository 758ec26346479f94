#include "change_tracker.h"

#include "hotfire/formats/outputs_proto.h"

namespace hotfire::server {

ChangeTracker::ChangeTracker(int detectors)
    : flags_(detectors, 0), states_(detectors, v1::DETECTOR_STATE_UNSPECIFIED) {}

void ChangeTracker::Reset() { have_previous_ = false; }

void ChangeTracker::Seed(std::span<const DetectorOutput> previous) {
  for (size_t d = 0; d < previous.size() && d < flags_.size(); ++d) {
    flags_[d] = formats::FlagBits(previous[d]);
    states_[d] = formats::DetectorStateToProto(previous[d].state);
  }
  have_previous_ = true;
}

void ChangeTracker::Step(int64_t sequence, int64_t t_ns, std::span<const DetectorOutput> row,
                         v1::DetectorChanges* out) {
  for (size_t d = 0; d < row.size() && d < flags_.size(); ++d) {
    const uint32_t flags = formats::FlagBits(row[d]);
    const v1::DetectorStateProto state = formats::DetectorStateToProto(row[d].state);
    if (!have_previous_ || flags != flags_[d] || state != states_[d]) {
      if (out != nullptr) {
        v1::DetectorChange* change = out->add_changes();
        change->set_sequence(sequence);
        change->set_t_ns(t_ns);
        change->set_detector(static_cast<int32_t>(d));
        change->set_flags(flags);
        change->set_state(state);
      }
      flags_[d] = flags;
      states_[d] = state;
    }
  }
  have_previous_ = true;
}

}  // namespace hotfire::server
