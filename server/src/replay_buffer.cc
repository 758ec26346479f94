#include "replay_buffer.h"

#include <algorithm>

namespace hotfire::server {

ReplayBuffer::ReplayBuffer(int64_t capacity, int channels, int detectors)
    : capacity_(std::max<int64_t>(capacity, 0)), channels_(channels), detectors_(detectors) {}

void ReplayBuffer::Append(int64_t sequence, int64_t t_ns, std::span<const double> inputs,
                          std::span<const DetectorOutput> outputs) {
  if (capacity_ == 0) {
    dropped_any_ = true;
    last_dropped_sequence_ = sequence;
    last_dropped_t_ns_ = t_ns;
    last_dropped_outputs_.assign(outputs.begin(), outputs.end());
    return;
  }
  if (size_ < capacity_) {
    // Still growing: the ring is the vectors in order (head_ stays 0). The vectors are reserved
    // at their full size on the first sample, so they never reallocate (no copy of what is held,
    // no slack past the capacity); the pages are only touched, so only resident, as samples
    // arrive.
    if (size_ == 0) Reserve();
    sequences_.push_back(sequence);
    times_.push_back(t_ns);
    inputs_.insert(inputs_.end(), inputs.begin(), inputs.end());
    outputs_.insert(outputs_.end(), outputs.begin(), outputs.end());
    ++size_;
    return;
  }
  // Full: the oldest slot is overwritten; remember what it held.
  const int64_t slot = head_;
  dropped_any_ = true;
  last_dropped_sequence_ = sequences_[slot];
  last_dropped_t_ns_ = times_[slot];
  const auto old = outputs_.begin() + slot * detectors_;
  last_dropped_outputs_.assign(old, old + detectors_);
  sequences_[slot] = sequence;
  times_[slot] = t_ns;
  std::copy(inputs.begin(), inputs.end(), inputs_.begin() + slot * channels_);
  std::copy(outputs.begin(), outputs.end(), outputs_.begin() + slot * detectors_);
  head_ = head_ + 1 == capacity_ ? 0 : head_ + 1;
}

void ReplayBuffer::Reserve() {
  const auto slots = static_cast<size_t>(capacity_);
  sequences_.reserve(slots);
  times_.reserve(slots);
  inputs_.reserve(slots * static_cast<size_t>(channels_));
  outputs_.reserve(slots * static_cast<size_t>(detectors_));
}

int64_t ReplayBuffer::LowerBound(int64_t sequence) const {
  int64_t lo = 0;
  int64_t hi = size_;
  while (lo < hi) {
    const int64_t mid = lo + (hi - lo) / 2;
    if (this->sequence(mid) < sequence) {
      lo = mid + 1;
    } else {
      hi = mid;
    }
  }
  return lo;
}

void ReplayBuffer::Release() {
  capacity_ = 0;
  head_ = 0;
  size_ = 0;
  // Assigning a new vector frees the memory (`= {}` would only clear it).
  sequences_ = std::vector<int64_t>();
  times_ = std::vector<int64_t>();
  inputs_ = std::vector<double>();
  outputs_ = std::vector<DetectorOutput>();
  last_dropped_outputs_ = std::vector<DetectorOutput>();
}

size_t ReplayBuffer::ApproximateBytes() const {
  // What is resident: the slots written so far (the reserved rest is address space only).
  return sequences_.size() * sizeof(int64_t) + times_.size() * sizeof(int64_t) + inputs_.size() * sizeof(double) +
         (outputs_.size() + last_dropped_outputs_.capacity()) * sizeof(DetectorOutput);
}

}  // namespace hotfire::server
