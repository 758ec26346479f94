// Kalman residual (section 3.2 of the paper): the extended Kalman filter on x = [P2, d] of
// Eq. (6) (ekf.h), reporting one of (EkfResidualConfig::residual):
//  - the paper's residual, predicted outlet pressure minus measured outlet pressure, taken from
//    the prediction BEFORE the measurement update (after the update the filter has already pulled
//    its estimate toward the measurement, which hides a fault): S1 = "outlet pressure below model";
//  - that residual divided by sqrt(S), the innovation's predicted standard deviation;
//  - d_hat minus its reference mean: a slow leak that the filter absorbs into d.
// Value type, not thread-safe; Step never allocates.
#ifndef HOTFIRE_EKF_RESIDUAL_H_
#define HOTFIRE_EKF_RESIDUAL_H_

#include <cmath>
#include <string>
#include <string_view>
#include <utility>

#include "absl/status/statusor.h"
#include "hotfire/ekf.h"
#include "hotfire/ieee_sqrt.h"
#include "hotfire/reference_mean.h"
#include "hotfire/residual_generator.h"
#include "hotfire/run_channels.h"
#include "hotfire/run_config.h"

namespace hotfire {

class EkfResidual {
 public:
  static absl::StatusOr<EkfResidual> Create(const EkfResidualConfig& config, const RunChannels& channels,
                                            std::string_view field);
  // Inline: the per-sample path of an EKF detector.
  // `learn`: false while the detector holds a fault: d is not updated (ekf.h, adapt_d) and its
  // reference does not take d_hat in, so the filter does not absorb the fault it flags.
  ResidualSample Step(const SampleView& sample, bool learn) {
    ResidualSample out;
    const EkfStep step = ekf_.Step(sample.si[p1_], sample.si[q_], sample.si[p2_], sample.dt_s, learn);
    out.fault = step.fault;
    if (out.fault != InputFault::kNone || !step.initialized) return out;
    out.estimate = step.predicted_p2;
    out.nis = step.nis;
    out.covariance = step.d_variance;
    const double prediction_minus_measurement = -step.innovation;
    switch (kind_) {
      case EkfResidualKind::kPredictionMinusMeasurement:
        out.residual = prediction_minus_measurement;
        break;
      case EkfResidualKind::kNormalizedInnovation:
        out.residual = prediction_minus_measurement / IeeeSqrt(step.innovation_variance);
        break;
      case EkfResidualKind::kParameterDeviation: {
        const double reference = reference_.Step(step.d_estimate, learn);
        out.estimate = step.d_estimate;
        out.residual = step.d_estimate - reference;  // NaN while the reference warms up
        break;
      }
    }
    out.available = !std::isnan(out.residual);
    return out;
  }
  FlagNames flag_names() const { return names_; }

 private:
  EkfResidual(OutletPressureEkf ekf, ReferenceMean reference, EkfResidualKind kind, int p1, int p2, int q,
              FlagNames names)
      : ekf_(std::move(ekf)), reference_(std::move(reference)), kind_(kind), p1_(p1), p2_(p2), q_(q),
        names_(std::move(names)) {}

  OutletPressureEkf ekf_;
  ReferenceMean reference_;  // of d_hat, for kParameterDeviation
  EkfResidualKind kind_;
  int p1_, p2_, q_;
  FlagNames names_;
};

}  // namespace hotfire

#endif  // HOTFIRE_EKF_RESIDUAL_H_
