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
  DropSlot(slot);
  sequences_[slot] = sequence;
  times_[slot] = t_ns;
  std::copy(inputs.begin(), inputs.end(), inputs_.begin() + slot * channels_);
  std::copy(outputs.begin(), outputs.end(), outputs_.begin() + slot * detectors_);
  head_ = head_ + 1 == capacity_ ? 0 : head_ + 1;
}

void ReplayBuffer::AppendBatch(int64_t first_sequence, std::span<const int64_t> t_ns,
                               std::span<const std::span<const double>> columns,
                               std::span<const DetectorOutput> outputs) {
  const auto m = static_cast<int64_t>(t_ns.size());
  if (m == 0) return;
  const auto d = static_cast<size_t>(detectors_);
  // Only the last `capacity_` samples of the batch can stay (none with capacity 0); the ones
  // before them are dropped as soon as they would be appended, and the last of those is the
  // last dropped.
  int64_t i = 0;
  if (m > capacity_) {
    i = m - capacity_;
    // Whatever the ring held is dropped too, but sample i - 1 of the batch is dropped last.
    RememberDropped(first_sequence + i - 1, t_ns[i - 1], outputs.subspan((i - 1) * d, d));
    // The ring is then exactly the batch's last capacity_ samples, from slot 0.
    sequences_.clear();
    times_.clear();
    inputs_.clear();
    outputs_.clear();
    head_ = 0;
    size_ = 0;
  }
  if (size_ == 0 && i < m) Reserve();
  while (i < m) {
    int64_t slot = 0;
    int64_t run = 0;
    if (size_ < capacity_) {  // growing: append at the end of the vectors
      slot = size_;
      run = std::min(m - i, capacity_ - size_);
      sequences_.resize(static_cast<size_t>(size_ + run));
      times_.resize(static_cast<size_t>(size_ + run));
      inputs_.resize(static_cast<size_t>((size_ + run) * channels_));
      outputs_.resize(static_cast<size_t>(size_ + run) * d);
      size_ += run;
    } else {  // full: overwrite from the oldest slot up to the end of the vectors
      slot = head_;
      run = std::min(m - i, capacity_ - head_);
      DropSlot(slot + run - 1);  // the newest of the overwritten slots is dropped last
      head_ = slot + run == capacity_ ? 0 : slot + run;
    }
    for (int64_t k = 0; k < run; ++k) sequences_[slot + k] = first_sequence + i + k;
    std::copy_n(t_ns.begin() + i, run, times_.begin() + slot);
    for (int c = 0; c < channels_; ++c) {
      const std::span<const double> column = columns[c];
      double* to = inputs_.data() + slot * channels_ + c;
      for (int64_t k = 0; k < run; ++k) to[k * channels_] = column[i + k];
    }
    std::copy_n(outputs.begin() + i * d, run * d, outputs_.begin() + slot * d);
    i += run;
  }
}

void ReplayBuffer::DropSlot(int64_t slot) {
  RememberDropped(sequences_[slot], times_[slot],
                  std::span<const DetectorOutput>(outputs_).subspan(static_cast<size_t>(slot * detectors_),
                                                                      static_cast<size_t>(detectors_)));
}

void ReplayBuffer::RememberDropped(int64_t sequence, int64_t t_ns, std::span<const DetectorOutput> row) {
  dropped_any_ = true;
  last_dropped_sequence_ = sequence;
  last_dropped_t_ns_ = t_ns;
  last_dropped_outputs_.assign(row.begin(), row.end());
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
