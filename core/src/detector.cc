#include "hotfire/detector.h"

#include <utility>
#include <variant>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace hotfire {
namespace {

bool ValidNameCharacter(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '.' ||
         c == '-';
}

using GeneratorVariant = std::variant<SignalResidual, PassthroughResidual, RlsResidual, EkfResidual, Redline,
                                      MultivariateResidual, GroupVote>;

template <typename Generator>
absl::StatusOr<GeneratorVariant> Wrap(absl::StatusOr<Generator> generator) {
  if (!generator.ok()) return generator.status();
  return GeneratorVariant(*std::move(generator));
}

// Builds the residual generator or decision rule of `config`; the kind's field name is appended
// to `field`.
absl::StatusOr<GeneratorVariant> MakeGenerator(const DetectorConfig& config, const RunChannels& channels,
                                               const std::string& field, std::span<const std::string> earlier) {
  struct Visitor {
    const RunChannels& channels;
    const std::string& field;
    std::span<const std::string> earlier;
    absl::StatusOr<GeneratorVariant> operator()(const SignalResidualConfig& c) const {
      return Wrap(SignalResidual::Create(c, channels, field + ".signal"));
    }
    absl::StatusOr<GeneratorVariant> operator()(const PassthroughResidualConfig& c) const {
      return Wrap(PassthroughResidual::Create(c, channels, field + ".passthrough"));
    }
    absl::StatusOr<GeneratorVariant> operator()(const RlsResidualConfig& c) const {
      return Wrap(RlsResidual::Create(c, channels, field + ".rls"));
    }
    absl::StatusOr<GeneratorVariant> operator()(const EkfResidualConfig& c) const {
      return Wrap(EkfResidual::Create(c, channels, field + ".ekf"));
    }
    absl::StatusOr<GeneratorVariant> operator()(const RedlineConfig& c) const {
      return Wrap(Redline::Create(c, channels, field + ".redline"));
    }
    absl::StatusOr<GeneratorVariant> operator()(const MultivariateResidualConfig& c) const {
      return Wrap(MultivariateResidual::Create(c, channels, field + ".multivariate"));
    }
    absl::StatusOr<GeneratorVariant> operator()(const GroupConfig& c) const {
      return Wrap(GroupVote::Create(c, earlier, field + ".group"));
    }
  };
  return std::visit(Visitor{channels, field, earlier}, config.kind);
}

absl::Status ValidateName(const DetectorConfig& config, const std::string& path) {
  if (config.name.empty()) return absl::InvalidArgumentError(absl::StrCat(path, ".name: must not be empty"));
  if (config.name.size() > Detector::kMaxNameLength) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ".name: at most ", Detector::kMaxNameLength, " characters, got ", config.name.size()));
  }
  for (char c : config.name) {
    if (!ValidNameCharacter(c)) {
      return absl::InvalidArgumentError(
          absl::StrCat(path, ".name: '", config.name, "' may only hold letters, digits, '_', '.' and '-'"));
    }
  }
  const std::pair<const std::string*, const char*> meanings[] = {{&config.s1_meaning, ".s1_meaning"},
                                                                 {&config.s2_meaning, ".s2_meaning"}};
  for (const auto& [meaning, name] : meanings) {
    if (meaning->size() > Detector::kMaxMeaningLength) {
      return absl::InvalidArgumentError(absl::StrCat(path, name, ": at most ", Detector::kMaxMeaningLength,
                                                     " characters, got ", meaning->size()));
    }
  }
  return absl::OkStatus();
}

absl::Status ValidateHold(const FaultHoldConfig& hold, DetectorKind kind, const std::string& path) {
  if (!hold.enabled) return absl::OkStatus();
  if (!UsesCusum(kind)) {
    return absl::InvalidArgumentError(absl::StrCat(path, ".hold: a ", std::string(DetectorKindName(kind)),
                                                   " learns nothing to hold (hold is for CUSUM detectors)"));
  }
  if (!(hold.sum_fraction >= 0.0 && hold.sum_fraction <= 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ".hold.sum_fraction: must be in [0, 1], got ", hold.sum_fraction));
  }
  if (hold.settle_samples < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ".hold.settle_samples: must be >= 0, got ", hold.settle_samples));
  }
  if (!(hold.release_fraction > 0.0 && hold.release_fraction <= 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ".hold.release_fraction: must be in (0, 1], got ", hold.release_fraction));
  }
  if (hold.max_hold_samples < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ".hold.max_hold_samples: must be >= 0, got ", hold.max_hold_samples));
  }
  return absl::OkStatus();
}

absl::Status ValidateArmingSettle(const DetectorConfig& config, DetectorKind kind, const std::string& path) {
  const int64_t settle = config.arming_settle_samples;
  if (settle == 0) return absl::OkStatus();
  if (!UsesCusum(kind)) {
    return absl::InvalidArgumentError(absl::StrCat(path, ".arming_settle: a ", std::string(DetectorKindName(kind)),
                                                   " has no references to settle (arming_settle is for CUSUM detectors)"));
  }
  if (settle < 0 || settle > Detector::kMaxArmingSettleSamples) {
    return absl::InvalidArgumentError(absl::StrCat(path, ".arming_settle: must be in [0, ",
                                                   Detector::kMaxArmingSettleSamples, "] samples, got ", settle));
  }
  return absl::OkStatus();
}

// DetectorConfig::trend_samples compensates a rolling-mean reference: signal and rls detectors whose
// reference is one.
absl::Status ValidateTrend(const DetectorConfig& config, DetectorKind kind, const std::string& path) {
  if (config.trend_samples == 0) return absl::OkStatus();
  const ReferenceConfig* reference = nullptr;
  if (const auto* signal = std::get_if<SignalResidualConfig>(&config.kind)) reference = &signal->reference;
  if (const auto* rls = std::get_if<RlsResidualConfig>(&config.kind)) reference = &rls->reference;
  if (reference == nullptr) {
    return absl::InvalidArgumentError(absl::StrCat(path, ".trend: a ", std::string(DetectorKindName(kind)),
                                                   " detector has no rolling reference to compensate (trend is for "
                                                   "signal and rls detectors)"));
  }
  if (reference->kind != ReferenceKind::kRollingMean) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ".trend: needs a rolling-mean reference (a calibration mean does not lag a drift)"));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<Detector> Detector::Create(const DetectorConfig& config, int index, const RunChannels& channels,
                                          std::string_view field, std::span<const std::string> earlier) {
  const std::string path(field);
  if (absl::Status s = ValidateName(config, path); !s.ok()) return s;
  const DetectorKind kind = KindOf(config);
  absl::StatusOr<Generator> generator = MakeGenerator(config, channels, path, earlier);
  if (!generator.ok()) return generator.status();
  if (absl::Status s = ValidateHold(config.hold, kind, path); !s.ok()) return s;
  if (absl::Status s = ValidateArmingSettle(config, kind, path); !s.ok()) return s;
  std::optional<AdaptiveDelta> delta;
  std::optional<Cusum> cusum;
  if (UsesCusum(kind)) {
    absl::StatusOr<AdaptiveDelta> d = AdaptiveDelta::Create(config.delta);
    if (!d.ok()) return absl::InvalidArgumentError(absl::StrCat(path, ".delta.", d.status().message()));
    delta = *std::move(d);
  }
  // A redline or a group uses only the merge gap of its CUSUM settings; validate them all the same.
  absl::StatusOr<Cusum> c = Cusum::Create(config.cusum);
  if (!c.ok()) return absl::InvalidArgumentError(absl::StrCat(path, ".cusum.", c.status().message()));
  if (UsesCusum(kind)) cusum = *std::move(c);
  Detector detector(config.name, kind, *std::move(generator), std::move(delta), std::move(cusum), config.hold, index,
                    config.cusum.episode_merge_gap_ns);
  detector.arming_settle_samples_ = config.arming_settle_samples;
  detector.settle_remaining_ = config.arming_settle_samples;  // a run starts armed: it settles first
  if (config.trend_samples != 0) {
    if (absl::Status s = ValidateTrend(config, kind, path); !s.ok()) return s;
    absl::StatusOr<ReferenceTrend> trend = ReferenceTrend::Create(config.trend_samples);
    if (!trend.ok()) return absl::InvalidArgumentError(absl::StrCat(path, ".trend: ", trend.status().message()));
    detector.trend_ = *std::move(trend);
  }
  return detector;
}

void Detector::SetArmed(bool armed) {
  if (armed && !armed_) {
    settle_remaining_ = arming_settle_samples_;
    if (trend_) trend_->Restart();
  }
  armed_ = armed;
}

Detector::Detector(std::string name, DetectorKind kind, Generator generator, std::optional<AdaptiveDelta> delta,
                   std::optional<Cusum> cusum, FaultHoldConfig hold, int index, int64_t merge_gap_ns)
    : name_(std::move(name)),
      kind_(kind),
      generator_(std::move(generator)),
      delta_(std::move(delta)),
      cusum_(std::move(cusum)),
      hold_(hold),
      flag_names_(std::visit([](const auto& g) { return FlagNames(g.flag_names()); }, generator_)),
      s1_episodes_(index, FlagDirection::kS1, merge_gap_ns),
      s2_episodes_(index, FlagDirection::kS2, merge_gap_ns) {}

DetectorOutput Detector::HeldOutput(InputFault fault) {
  ++input_faults_[static_cast<int>(fault)];
  DetectorOutput out;
  out.state = DetectorState::kInputInvalid;
  out.input_fault = fault;
  out.delta = last_delta_;
  if (cusum_) {
    out.s1 = cusum_->s1();
    out.s2 = cusum_->s2();
  }
  return out;
}

DetectorOutput Detector::Refuse(InputFault fault) { return HeldOutput(fault); }

DetectorOutput Detector::Step(const SampleView& sample, std::vector<AlarmEvent>* events) {
  DetectorOutput out;
  StepInto(sample, events, &out);
  return out;
}

template <ResidualGenerator G>
[[gnu::flatten, gnu::noinline]] void Detector::StepWith(G& generator, const SampleView& sample,
                                                        std::vector<AlarmEvent>* events, DetectorOutput* output) {
  const bool held = holding_;
  // arming_settle: the first armed samples after arming decide nothing (reported as calibrating).
  settling_ = armed_ && settle_remaining_ > 0;
  if (settling_) [[unlikely]] --settle_remaining_;
  ResidualSample r = generator.Step(sample, !held);
  if (trend_ && r.available) [[unlikely]] r.residual = trend_->Adjust(r.residual, !held);
  if (r.fault != InputFault::kNone) [[unlikely]] {
    *output = HeldOutput(r.fault);
    output->estimate = r.estimate;
    return;
  }
  DetectorOutput out;
  out.estimate = r.estimate;
  out.nis = r.nis;
  out.covariance = r.covariance;
  out.residual = r.residual;
  if (r.available) {
    DeltaStep d;
    if (held) [[unlikely]] {
      // A held sample: delta neither filters nor takes the (faulty) residual into its window.
      d = DeltaStep{last_delta_, true, false, last_at_floor_};
    } else {
      d = delta_->Step(r.residual, flagged_previous_);
    }
    if (d.ready) {
      out.delta = d.delta;
      out.delta_at_floor = d.at_floor;
      last_delta_ = d.delta;
      last_at_floor_ = d.at_floor;
      if (d.calibrating || !armed_ || settling_) [[unlikely]] {
        out.state = d.calibrating || settling_ ? DetectorState::kCalibrating : DetectorState::kDisarmed;
        cusum_->Reset();
        variance_change_ = false;
      } else {
        // While held, the sums drift by release_fraction * delta (hysteresis, FaultHoldConfig).
        const CusumStep c = held && hold_.release_fraction != 1.0
                                ? cusum_->StepWithDrift(r.residual, d.delta, hold_.release_fraction * d.delta)
                                : cusum_->Step(r.residual, d.delta);
        out.state = DetectorState::kMonitoring;
        out.s1 = c.s1;
        out.s2 = c.s2;
        out.flag_s1 = c.flag_s1;
        out.flag_s2 = c.flag_s2;
        variance_change_ = c.variance_change;
      }
    }
  }
  if (hold_.enabled) [[unlikely]] UpdateHold(out);
  FinishStep(sample.t_ns, out, events, output);
}

// always_inline (and FinishStep below): inside StepWith, so that its DetectorOutput, whose address
// a call would take, can stay in registers, and a sample pays no prologue for either.
[[gnu::always_inline]] inline void Detector::UpdateHold(const DetectorOutput& out) {
  const bool monitoring = out.state == DetectorState::kMonitoring;
  const double building = hold_.sum_fraction * cusum_->config().lambda * out.delta;
  // A variance change (the variance guard saw both sums build) is not held: delta adapts to the
  // wider residual (Eq. 8-9), as the paper's adaptive threshold intends for a noise burst.
  const bool condition = monitoring && !variance_change_ &&
                         (out.flag_s1 || out.flag_s2 || out.s1 > building || out.s2 > building);
  if (!condition) {
    released_ = false;
    held_samples_ = 0;
    holding_ = false;
    nominal_samples_ = monitoring ? nominal_samples_ + 1 : 0;
    return;
  }
  // A flag before the detector settled is not held: its reference learns it (the flag fades, as
  // a change), and the detector settles anew once it is gone.
  if (!holding_ && nominal_samples_ < hold_.settle_samples) released_ = true;
  nominal_samples_ = 0;
  if (released_) {
    holding_ = false;
    return;
  }
  if (holding_) ++held_samples_;
  if (hold_.max_hold_samples > 0 && held_samples_ >= hold_.max_hold_samples) {
    released_ = true;
    holding_ = false;
    return;
  }
  holding_ = true;
}

// A switch on the kind rather than std::visit: one predictable jump to a function that holds one
// generator's whole sample, so each kind's residual stays in registers (no merge of the
// generators' results) and each kind's path has its own register allocation.
void Detector::StepInto(const SampleView& sample, std::vector<AlarmEvent>* events, DetectorOutput* output) {
  switch (kind_) {
    case DetectorKind::kSignal: return StepWith(*std::get_if<SignalResidual>(&generator_), sample, events, output);
    case DetectorKind::kPassthrough:
      return StepWith(*std::get_if<PassthroughResidual>(&generator_), sample, events, output);
    case DetectorKind::kRls: return StepWith(*std::get_if<RlsResidual>(&generator_), sample, events, output);
    case DetectorKind::kEkf: return StepWith(*std::get_if<EkfResidual>(&generator_), sample, events, output);
    case DetectorKind::kRedline: return StepRedlineInto(*std::get_if<Redline>(&generator_), sample, events, output);
    case DetectorKind::kGroup: return StepGroupInto(*std::get_if<GroupVote>(&generator_), sample, events, output);
    case DetectorKind::kMultivariate:
      return StepWith(*std::get_if<MultivariateResidual>(&generator_), sample, events, output);
  }
}

void Detector::StepRedlineInto(const Redline& redline, const SampleView& sample, std::vector<AlarmEvent>* events,
                               DetectorOutput* output) {
  const RedlineStep step = redline.Step(sample);
  if (step.fault != InputFault::kNone) {
    *output = HeldOutput(step.fault);
    return;
  }
  DetectorOutput out;
  out.residual = step.value;
  out.estimate = step.value;
  out.state = armed_ ? DetectorState::kMonitoring : DetectorState::kDisarmed;
  out.flag_s1 = armed_ && step.above_high;
  out.flag_s2 = armed_ && step.below_low;
  FinishStep(sample.t_ns, out, events, output);
}

void Detector::StepGroupInto(GroupVote& group, const SampleView& sample, std::vector<AlarmEvent>* events,
                             DetectorOutput* output) {
  const GroupStep step = group.Step(sample.outputs);
  if (step.state == DetectorState::kInputInvalid) {
    *output = HeldOutput(step.input_fault);
    output->residual = step.count;
    return;
  }
  DetectorOutput out;
  out.residual = step.count;
  out.estimate = step.count;
  out.s1 = step.count;
  out.state = armed_ ? step.state : DetectorState::kDisarmed;
  out.flag_s1 = armed_ && step.flagged;
  FinishStep(sample.t_ns, out, events, output);
}

[[gnu::always_inline]] inline void Detector::FinishStep(int64_t t_ns, const DetectorOutput& out,
                                                        std::vector<AlarmEvent>* events, DetectorOutput* output) {
  flagged_previous_ = out.flag_s1 || out.flag_s2;
  s1_episodes_.Step(t_ns, out.flag_s1, events);
  s2_episodes_.Step(t_ns, out.flag_s2, events);
  *output = out;
}

void Detector::Finish(int64_t t_ns, std::vector<AlarmEvent>* events) {
  s1_episodes_.Finish(t_ns, events);
  s2_episodes_.Finish(t_ns, events);
}

}  // namespace hotfire
