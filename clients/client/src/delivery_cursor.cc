#include "hotfire/client/delivery_cursor.h"

#include <algorithm>

#include "erase_front.h"

namespace hotfire::client {

void DeliveryCursor::TrimFront(v1::Outputs* outputs, int64_t count) {
  if (count <= 0) return;
  count = std::min<int64_t>(count, outputs->t_ns_size());
  EraseFront(outputs->mutable_t_ns(), count);
  for (v1::DetectorSeries& d : *outputs->mutable_detectors()) {
    EraseFront(d.mutable_residual(), count);
    EraseFront(d.mutable_delta(), count);
    EraseFront(d.mutable_s1(), count);
    EraseFront(d.mutable_s2(), count);
    EraseFront(d.mutable_flags(), count);
    EraseFront(d.mutable_state(), count);
    EraseFront(d.mutable_input_fault(), count);
    EraseFront(d.mutable_estimate(), count);
    EraseFront(d.mutable_nis(), count);
    EraseFront(d.mutable_covariance(), count);
  }
  outputs->set_first_sequence(outputs->first_sequence() + count);
}

bool DeliveryCursor::Admit(v1::Outputs* outputs) {
  const int64_t n = outputs->t_ns_size();
  if (n == 0) return false;
  const int64_t last = outputs->first_sequence() + n - 1;
  if (last <= outputs_through_) {
    duplicate_samples_ += n;
    return false;
  }
  if (outputs->first_sequence() <= outputs_through_) {
    const int64_t seen = outputs_through_ - outputs->first_sequence() + 1;
    duplicate_samples_ += seen;
    TrimFront(outputs, seen);
  }
  outputs_through_ = last;
  return true;
}

bool DeliveryCursor::Admit(v1::DetectorChanges* changes) {
  if (changes->last_sequence() <= outputs_through_) {
    duplicate_samples_ += std::max<int64_t>(0, changes->last_sequence() - changes->first_sequence() + 1);
    return false;
  }
  if (changes->first_sequence() <= outputs_through_) {
    duplicate_samples_ += outputs_through_ - changes->first_sequence() + 1;
    auto* list = changes->mutable_changes();
    const int64_t through = outputs_through_;
    list->erase(std::remove_if(list->begin(), list->end(),
                               [through](const v1::DetectorChange& c) { return c.sequence() <= through; }),
                list->end());
    changes->set_first_sequence(outputs_through_ + 1);
  }
  outputs_through_ = changes->last_sequence();
  return true;
}

bool DeliveryCursor::Admit(const v1::AlarmEvent& event) {
  if (event.id() <= event_id_) {
    ++duplicate_events_;
    return false;
  }
  event_id_ = event.id();
  return true;
}

}  // namespace hotfire::client
