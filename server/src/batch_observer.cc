#include "hotfire/server/batch_observer.h"

#include <algorithm>
#include <cmath>
#include <utility>
#include <variant>

namespace hotfire::server {

void BatchObserver::Set(std::unique_ptr<SessionObserver> observer, const RunConfig& config) {
  observer_ = std::move(observer);
  detectors_ = static_cast<int>(config.detectors.size());
  per_detector_.assign(detectors_, {});
  is_ekf_.assign(detectors_, 0);
  max_covariance_.assign(detectors_, std::nan(""));
  for (int d = 0; d < detectors_; ++d) {
    const DetectorConfig& detector = config.detectors[d];
    is_ekf_[d] = std::holds_alternative<EkfResidualConfig>(detector.kind);
    if (const auto* rls = std::get_if<RlsResidualConfig>(&detector.kind)) max_covariance_[d] = rls->max_covariance;
  }
}

void BatchObserver::Observe(std::span<const DetectorOutput> outputs, std::span<const AlarmEvent> engine_events,
                            int64_t m, int64_t skip) {
  if (!observer_) return;
  if (!observed_) {  // the batch's first slice
    observation_.samples_accepted = 0;
    observation_.duplicate_samples = 0;
    std::fill(per_detector_.begin(), per_detector_.end(), DetectorBatchObservation{});
  }
  observed_ = true;
  observation_.samples_accepted += m;
  observation_.duplicate_samples += skip;
  for (int d = 0; d < detectors_; ++d) {
    DetectorBatchObservation& o = per_detector_[d];
    bool delta_seen = false;
    // Backwards for the "last sample" fields, so the scan of those stops early.
    for (int64_t i = m - 1; i >= 0; --i) {
      const DetectorOutput& out = outputs[static_cast<size_t>(i * detectors_ + d)];
      if (out.state == DetectorState::kInputInvalid) ++o.invalid_inputs[static_cast<size_t>(out.input_fault)];
      if (!delta_seen && !std::isnan(out.delta)) {
        delta_seen = true;
        o.delta_at_floor = out.delta_at_floor;
        o.delta_zero = out.delta == 0;
      }
      if (is_ekf_[d] && out.state == DetectorState::kMonitoring && std::isfinite(out.nis)) {
        o.nis_sum += out.nis;
        ++o.nis_samples;
      }
    }
    o.invalid_inputs[0] = 0;
    const DetectorOutput& last = outputs[static_cast<size_t>((m - 1) * detectors_ + d)];
    o.last_state = last.state;
    o.covariance_at_bound = !std::isnan(max_covariance_[d]) && last.covariance >= max_covariance_[d];
  }
  for (const AlarmEvent& e : engine_events) {
    per_detector_[e.detector].alarms_raised += e.kind == AlarmEvent::Kind::kRaised;
  }
  observation_.detectors = per_detector_;
}

void BatchObserver::ObserveDuplicates(int64_t n) {
  if (!observer_) return;
  observed_ = true;
  observation_.samples_accepted = 0;
  observation_.duplicate_samples = n;
  observation_.detectors = {};
}

void BatchObserver::End(double processing_seconds) {
  if (!observed_ || !observer_) return;
  observation_.processing_seconds = processing_seconds;
  observer_->OnBatch(observation_);
}

void BatchObserver::OnBatchRejected(v1::BatchRejected::Reason reason, int64_t samples) {
  if (observer_) observer_->OnBatchRejected(reason, samples);
}

void BatchObserver::OnAttach(bool resume) {
  if (observer_) observer_->OnAttach(resume);
}

void BatchObserver::OnClose(v1::SessionState state) {
  if (!observer_) return;
  observer_->OnClose(state);
  observer_.reset();
}

}  // namespace hotfire::server
