// Parameter-identification residual (section 3.1 of the paper): c of Eq. (5),
// q = c * q^0.125 * sqrt(P1 - P2), estimated by recursive least squares (rls.h), and
// r(t) = c_hat(t) - reference(c_hat), the reference being the mean of c_hat over the preceding
// window (or a calibration window): "the difference between the identified parameter and its mean
// value estimated over time".
// S1 (r > 0) reads "flow coefficient above its reference": more flow than the pressure drop
// explains. Value type, not thread-safe; Step never allocates.
#ifndef HOTFIRE_RLS_RESIDUAL_H_
#define HOTFIRE_RLS_RESIDUAL_H_

#include <cmath>
#include <string_view>
#include <utility>

#include "absl/status/statusor.h"
#include "hotfire/reference_mean.h"
#include "hotfire/residual_generator.h"
#include "hotfire/rls.h"
#include "hotfire/run_channels.h"
#include "hotfire/run_config.h"

namespace hotfire {

class RlsResidual {
 public:
  static absl::StatusOr<RlsResidual> Create(const RlsResidualConfig& config, const RunChannels& channels,
                                            std::string_view field);
  // Inline: the per-sample path of an RLS detector.
  // `learn`: false while the detector holds a fault. c_hat keeps tracking c (that is what shows
  // the fault); its reference does not take it in.
  ResidualSample Step(const SampleView& sample, bool learn) {
    ResidualSample out;
    const double p2 = p2_ >= 0 ? sample.si[p2_] : p2_constant_;
    const RlsStep step = rls_.Step(sample.si[p1_], p2, sample.si[q_]);
    out.fault = step.fault;
    if (out.fault != InputFault::kNone || !rls_.initialized()) return out;
    out.estimate = step.c_hat;
    out.covariance = step.covariance;
    const double reference = reference_.Step(step.c_hat, learn);
    out.available = !std::isnan(reference);
    if (out.available) out.residual = step.c_hat - reference;
    return out;
  }
  FlagNames flag_names() const { return {"flow_coefficient_high", "flow_coefficient_low"}; }

 private:
  RlsResidual(CoefficientRls rls, ReferenceMean reference, int p1, int p2, double p2_constant, int q)
      : rls_(std::move(rls)), reference_(std::move(reference)), p1_(p1), p2_(p2), p2_constant_(p2_constant), q_(q) {}

  CoefficientRls rls_;
  ReferenceMean reference_;
  int p1_;
  int p2_;  // -1: constant outlet pressure
  double p2_constant_;
  int q_;
};

}  // namespace hotfire

#endif  // HOTFIRE_RLS_RESIDUAL_H_
