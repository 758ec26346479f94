// SessionObserver: what a session reports about itself for monitoring (hotfire::metrics turns it
// into Prometheus series; hotfire::server knows nothing of Prometheus).
//
// A session reports once per batch, never per sample: BatchObservation is computed in one pass
// over the outputs the session already has. Per detector it carries the state on the batch's last
// sample, invalid inputs by fault, delta at its floor or at zero, the EKF's normalised innovation
// squared (NIS) summed over the batch's monitoring samples, the RLS covariance at its bound and
// the alarms raised.
//
// Threading: every call is made with the session's mutex held, one at a time per session; an
// observer must not block and must not call back into the session. Different sessions call their
// observers concurrently.
#ifndef HOTFIRE_SERVER_SESSION_OBSERVER_H_
#define HOTFIRE_SERVER_SESSION_OBSERVER_H_

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "hotfire/detector_output.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::server {

// One detector over one batch.
struct DetectorBatchObservation {
  DetectorState last_state = DetectorState::kWarmingUp;  // on the batch's last sample
  // Samples of this batch whose inputs were unusable, by InputFault (index 0, kNone, stays 0).
  std::array<int64_t, kInputFaultCount> invalid_inputs{};
  bool delta_at_floor = false;  // last sample with a delta: raised to DeltaConfig::floor
  bool delta_zero = false;      // last sample with a delta: delta == 0 (the CUSUM then flags any residual)
  // EKF only: sum and count of the finite NIS (innovation^2 / S, dimensionless) on the batch's
  // monitoring samples (warm-up and disarmed transients are not what the filter is judged on).
  double nis_sum = 0;
  int64_t nis_samples = 0;
  bool covariance_at_bound = false;  // RLS only: last sample's covariance >= max_covariance (wind-up)
  int32_t alarms_raised = 0;         // RAISED events decided in this batch
};

struct BatchObservation {
  int64_t samples_accepted = 0;   // new samples the detectors processed
  int64_t duplicate_samples = 0;  // resent samples skipped (a resume)
  double processing_seconds = 0;  // wall time of Session::ProcessBatch, s
  // In the configuration's order; empty when the whole batch was resent (samples_accepted 0).
  std::span<const DetectorBatchObservation> detectors;
};

class SessionObserver {
 public:
  virtual ~SessionObserver() = default;
  virtual void OnBatch(const BatchObservation& batch) = 0;
  // A batch refused (BatchRejected): `samples` is the batch's sample count.
  virtual void OnBatchRejected(v1::BatchRejected::Reason reason, int64_t samples) = 0;
  // A stream attached; `resume` when the session had a stream before.
  virtual void OnAttach(bool resume) = 0;
  // The session closed with `state` (CLOSED, EXPIRED or ABANDONED); called once, last.
  virtual void OnClose(v1::SessionState state) = 0;
};

// Makes one observer per session, at creation. Thread-safe; outlives the registry using it.
class SessionObserverFactory {
 public:
  virtual ~SessionObserverFactory() = default;
  // `detector_kinds`: "signal", "passthrough", "rls", "ekf" or "redline", one per detector.
  virtual std::unique_ptr<SessionObserver> ForSession(const std::string& tenant,
                                                      std::span<const std::string> detector_kinds) = 0;
};

}  // namespace hotfire::server

#endif  // HOTFIRE_SERVER_SESSION_OBSERVER_H_
