// ReplayBuffer: a ring of the last `capacity` processed samples of a session, each with its
// sequence number, its time (ns on the run's sample clock), its raw input values (one per
// channel, in the channel's unit, as the bench sent them) and every detector's DetectorOutput.
// A resumed stream is re-sent its missed outputs from here; a watcher's history comes from here.
//
// Sequence numbers are increasing but not necessarily consecutive: a rejected batch whose
// sequence numbers were consumed leaves a hole. The ring remembers the flags and state of the
// last sample it dropped, so that changes can be computed for its oldest sample too.
//
// Memory grows with the samples held, up to capacity * (16 + 8 * channels + sizeof(DetectorOutput)
// * detectors) bytes: the full capacity is reserved on the first sample (address space), and pages
// become resident as they are written, so a session that never fills it never pays for the rest.
// Not thread-safe (the session's mutex guards it).
#ifndef HOTFIRE_SERVER_SRC_REPLAY_BUFFER_H_
#define HOTFIRE_SERVER_SRC_REPLAY_BUFFER_H_

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "hotfire/detector_output.h"

namespace hotfire::server {

class ReplayBuffer {
 public:
  ReplayBuffer(int64_t capacity, int channels, int detectors);

  // One processed sample. `inputs`: channels values; `outputs`: detectors values.
  void Append(int64_t sequence, int64_t t_ns, std::span<const double> inputs,
              std::span<const DetectorOutput> outputs);
  // A batch of consecutive samples, first_sequence, first_sequence + 1, ...: exactly what
  // t_ns.size() calls of Append would hold (the same slots, the same last dropped sample), with
  // block copies instead of one sample at a time (the per-batch path of the session).
  // `columns[c][i]`: channel c of sample i (the batch's column layout, each t_ns.size() long);
  // `outputs`: t_ns.size() rows of `detectors` values.
  void AppendBatch(int64_t first_sequence, std::span<const int64_t> t_ns,
                   std::span<const std::span<const double>> columns, std::span<const DetectorOutput> outputs);

  int64_t size() const { return size_; }
  int64_t capacity() const { return capacity_; }
  // Slot i, 0 the oldest held sample, size()-1 the newest.
  int64_t sequence(int64_t i) const { return sequences_[Physical(i)]; }
  int64_t t_ns(int64_t i) const { return times_[Physical(i)]; }
  std::span<const double> inputs(int64_t i) const {
    return {inputs_.data() + Physical(i) * channels_, static_cast<size_t>(channels_)};
  }
  std::span<const DetectorOutput> outputs(int64_t i) const {
    return {outputs_.data() + Physical(i) * detectors_, static_cast<size_t>(detectors_)};
  }
  // The first slot whose sequence is >= `sequence` (size() if none).
  int64_t LowerBound(int64_t sequence) const;

  // Whether a sample was ever dropped to make room, and what the last dropped one was.
  bool dropped_any() const { return dropped_any_; }
  int64_t last_dropped_sequence() const { return last_dropped_sequence_; }
  int64_t last_dropped_t_ns() const { return last_dropped_t_ns_; }
  std::span<const DetectorOutput> last_dropped_outputs() const { return last_dropped_outputs_; }

  // Frees everything (a closed session); the buffer is then empty with capacity 0.
  void Release();
  size_t ApproximateBytes() const;

 private:
  void Reserve();
  // Remembers slot `slot` as the last sample dropped, before it is overwritten.
  void DropSlot(int64_t slot);
  // Remembers (sequence, t_ns, row) as the last sample dropped.
  void RememberDropped(int64_t sequence, int64_t t_ns, std::span<const DetectorOutput> row);
  int64_t Physical(int64_t i) const {
    const int64_t p = head_ + i;
    return p >= capacity_ ? p - capacity_ : p;
  }

  int64_t capacity_;
  int channels_;
  int detectors_;
  int64_t head_ = 0;  // physical slot of the oldest sample
  int64_t size_ = 0;
  std::vector<int64_t> sequences_;
  std::vector<int64_t> times_;
  std::vector<double> inputs_;           // row-major: slot * channels + c
  std::vector<DetectorOutput> outputs_;  // row-major: slot * detectors + d
  bool dropped_any_ = false;
  int64_t last_dropped_sequence_ = -1;
  int64_t last_dropped_t_ns_ = 0;
  std::vector<DetectorOutput> last_dropped_outputs_;
};

}  // namespace hotfire::server

#endif  // HOTFIRE_SERVER_SRC_REPLAY_BUFFER_H_
