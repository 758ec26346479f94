// RunHistory: every sample a bench client has sent in a run since T0, with the arming commands
// between them, kept so that the run can be sent again, whole, to a new session when its
// session is lost with its server instance (KeptRun, the "keep the run" mode; docs/client.md).
//
// Bounded: each sample counts 8 bytes for its time and 8 per channel value (the doubles and
// int64s as they are held); Append refuses a batch that would take the total past max_bytes,
// with RESOURCE_EXHAUSTED saying how much is held, the limit and how long a run that fills:
// nothing is dropped silently, and what was kept stays whole.
//
// Batches are held as sent: in sequence order, each with the first_sequence the streamer gave
// it. Plain value type, not thread-safe.
#ifndef HOTFIRE_CLIENT_RUN_HISTORY_H_
#define HOTFIRE_CLIENT_RUN_HISTORY_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::client {

class RunHistory {
 public:
  // An arming command, applied before the sample at `position` (the run's sequence number that
  // came next when it was given).
  struct Arming {
    int64_t position = 0;
    std::string detector;
    bool armed = true;
  };

  // INVALID_ARGUMENT for max_bytes < 1.
  static absl::StatusOr<RunHistory> Create(int64_t max_bytes);

  // 8 bytes a time and a value: what `batch` would add.
  static int64_t BytesOf(const v1::SampleBatch& batch);

  // OK when `batch` fits; RESOURCE_EXHAUSTED otherwise, naming the batch's sequence, what is
  // held, the limit, and the samples it holds (the run's length so far).
  absl::Status CheckRoom(const v1::SampleBatch& batch) const;
  // Keeps `batch` (its first_sequence as the streamer gave it); CheckRoom's error otherwise,
  // keeping nothing of it.
  absl::Status Append(v1::SampleBatch batch);
  void AddArming(int64_t position, std::string detector, bool armed);
  // Lets go of everything held (the run is no longer kept): memory freed, counts back to zero.
  void Release();

  const std::vector<v1::SampleBatch>& batches() const { return batches_; }
  const std::vector<Arming>& armings() const { return armings_; }
  int64_t samples() const { return samples_; }
  int64_t bytes() const { return bytes_; }
  int64_t max_bytes() const { return max_bytes_; }

 private:
  explicit RunHistory(int64_t max_bytes) : max_bytes_(max_bytes) {}
  int64_t max_bytes_;
  int64_t bytes_ = 0;
  int64_t samples_ = 0;
  std::vector<v1::SampleBatch> batches_;
  std::vector<Arming> armings_;
};

}  // namespace hotfire::client

#endif  // HOTFIRE_CLIENT_RUN_HISTORY_H_
