// BatchObserver: turns a session's batches into the SessionObserver's reports (one
// BatchObservation per batch that stepped the detectors or was resent whole, never per sample),
// and holds the observer until the session closes.
//
// A batch is bracketed by Begin and End: between them Observe (the batch's outputs and engine
// events, one pass) or ObserveDuplicates records what End reports, with the wall time the
// caller measured (s). A batch that was rejected reports OnBatchRejected instead, at once.
// Without an observer every call does nothing.
//
// Not thread-safe (the session's mutex guards it); the observer is called on the caller's
// thread and must not block (session_observer.h).
#ifndef HOTFIRE_SERVER_BATCH_OBSERVER_H_
#define HOTFIRE_SERVER_BATCH_OBSERVER_H_

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "hotfire/detector_output.h"
#include "hotfire/run_config.h"
#include "hotfire/server/session_observer.h"

namespace hotfire::server {

class BatchObserver {
 public:
  // Starts observing with `observer` (null: stops); `config` says which detectors are EKF (NIS)
  // and RLS (covariance bound).
  void Set(std::unique_ptr<SessionObserver> observer, const RunConfig& config);
  bool active() const { return observer_ != nullptr; }

  void Begin() { observed_ = false; }
  // `outputs`: m rows of `detectors_` outputs (the batch's new samples, m >= 1); `skip`: the
  // batch's samples sent before. A batch stepped in slices calls it once per slice: the counts
  // add up and the last-sample fields are the batch's last.
  void Observe(std::span<const DetectorOutput> outputs, std::span<const AlarmEvent> engine_events, int64_t m,
               int64_t skip);
  // A batch sent before in full (a resume): nothing stepped.
  void ObserveDuplicates(int64_t n);
  // Reports the batch if Observe or ObserveDuplicates was called since Begin.
  void End(double processing_seconds);

  void OnBatchRejected(v1::BatchRejected::Reason reason, int64_t samples);
  void OnAttach(bool resume);
  // The last report: the observer is released.
  void OnClose(v1::SessionState state);

 private:
  std::unique_ptr<SessionObserver> observer_;
  int detectors_ = 0;
  std::vector<DetectorBatchObservation> per_detector_;
  BatchObservation observation_;
  bool observed_ = false;
  std::vector<uint8_t> is_ekf_;
  std::vector<double> max_covariance_;  // RLS detectors' bound, NaN for the others
};

}  // namespace hotfire::server

#endif  // HOTFIRE_SERVER_BATCH_OBSERVER_H_
