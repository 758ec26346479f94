#include "hotfire/detector.h"

#include <type_traits>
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

using GeneratorVariant = std::variant<SignalResidual, PassthroughResidual, RlsResidual, EkfResidual, Redline>;

template <typename Generator>
absl::StatusOr<GeneratorVariant> Wrap(absl::StatusOr<Generator> generator) {
  if (!generator.ok()) return generator.status();
  return GeneratorVariant(*std::move(generator));
}

// Builds the residual generator of `config`; the kind's field name is appended to `field`.
absl::StatusOr<GeneratorVariant> MakeGenerator(const DetectorConfig& config, const RunChannels& channels,
                                               const std::string& field) {
  struct Visitor {
    const RunChannels& channels;
    const std::string& field;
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
  };
  return std::visit(Visitor{channels, field}, config.kind);
}

}  // namespace

absl::StatusOr<Detector> Detector::Create(const DetectorConfig& config, int index, const RunChannels& channels,
                                          std::string_view field) {
  const std::string path(field);
  if (config.name.empty()) return absl::InvalidArgumentError(absl::StrCat(path, ".name: must not be empty"));
  if (config.name.size() > kMaxNameLength) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ".name: at most ", kMaxNameLength, " characters, got ", config.name.size()));
  }
  for (char c : config.name) {
    if (!ValidNameCharacter(c)) {
      return absl::InvalidArgumentError(
          absl::StrCat(path, ".name: '", config.name, "' may only hold letters, digits, '_', '.' and '-'"));
    }
  }
  absl::StatusOr<Generator> generator = MakeGenerator(config, channels, path);
  if (!generator.ok()) return generator.status();
  std::optional<AdaptiveDelta> delta;
  std::optional<Cusum> cusum;
  const bool is_redline = std::holds_alternative<Redline>(*generator);
  if (!is_redline) {
    absl::StatusOr<AdaptiveDelta> d = AdaptiveDelta::Create(config.delta);
    if (!d.ok()) return absl::InvalidArgumentError(absl::StrCat(path, ".delta.", d.status().message()));
    delta = *std::move(d);
  }
  // A redline uses only the merge gap of its CUSUM settings; validate them all the same.
  absl::StatusOr<Cusum> c = Cusum::Create(config.cusum);
  if (!c.ok()) return absl::InvalidArgumentError(absl::StrCat(path, ".cusum.", c.status().message()));
  if (!is_redline) cusum = *std::move(c);
  return Detector(config.name, *std::move(generator), std::move(delta), std::move(cusum), index,
                  config.cusum.episode_merge_gap_ns);
}

Detector::Detector(std::string name, Generator generator, std::optional<AdaptiveDelta> delta,
                   std::optional<Cusum> cusum, int index, int64_t merge_gap_ns)
    : name_(std::move(name)),
      generator_(std::move(generator)),
      delta_(std::move(delta)),
      cusum_(std::move(cusum)),
      flag_names_(std::visit([](const auto& g) { return g.flag_names(); }, generator_)),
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

DetectorOutput Detector::StepRedline(const Redline& redline, const SampleView& sample) {
  const RedlineStep step = redline.Step(sample);
  if (step.fault != InputFault::kNone) return HeldOutput(step.fault);
  DetectorOutput out;
  out.residual = step.value;
  out.estimate = step.value;
  out.state = armed_ ? DetectorState::kMonitoring : DetectorState::kDisarmed;
  out.flag_s1 = armed_ && step.above_high;
  out.flag_s2 = armed_ && step.below_low;
  return out;
}

static_assert(std::variant_size_v<GeneratorVariant> == 5 &&
                  std::is_same_v<std::variant_alternative_t<4, GeneratorVariant>, Redline>,
              "StepGenerator steps alternatives 0..3; the redline is the last one");

ResidualSample Detector::StepGenerator(const SampleView& sample) {
  // A switch on the alternative rather than std::visit: one predictable jump, and the signal
  // and passthrough steps (inline) are inlined here.
  switch (generator_.index()) {
    case 0: return std::get_if<0>(&generator_)->Step(sample);
    case 1: return std::get_if<1>(&generator_)->Step(sample);
    case 2: return std::get_if<2>(&generator_)->Step(sample);
    case 3: return std::get_if<3>(&generator_)->Step(sample);
    default: return {};  // a redline is stepped by StepRedline
  }
}

DetectorOutput Detector::Step(const SampleView& sample, std::vector<AlarmEvent>* events) {
  DetectorOutput out;
  StepInto(sample, events, &out);
  return out;
}

[[gnu::flatten]] void Detector::StepInto(const SampleView& sample, std::vector<AlarmEvent>* events, DetectorOutput* output) {
  DetectorOutput out;
  if (const Redline* redline = std::get_if<Redline>(&generator_)) {
    out = StepRedline(*redline, sample);
    if (out.state == DetectorState::kInputInvalid) {
      *output = out;
      return;
    }
  } else {
    const ResidualSample r = StepGenerator(sample);
    out.estimate = r.estimate;
    if (r.fault != InputFault::kNone) {
      *output = HeldOutput(r.fault);
      output->estimate = r.estimate;
      return;
    }
    out.nis = r.nis;
    out.covariance = r.covariance;
    out.residual = r.residual;
    if (r.available) {
      const DeltaStep d = delta_->Step(r.residual, flagged_previous_);
      if (d.ready) {
        out.delta = d.delta;
        out.delta_at_floor = d.at_floor;
        last_delta_ = d.delta;
        if (d.calibrating || !armed_) {
          out.state = d.calibrating ? DetectorState::kCalibrating : DetectorState::kDisarmed;
          cusum_->Reset();
        } else {
          const CusumStep c = cusum_->Step(r.residual, d.delta);
          out.state = DetectorState::kMonitoring;
          out.s1 = c.s1;
          out.s2 = c.s2;
          out.flag_s1 = c.flag_s1;
          out.flag_s2 = c.flag_s2;
        }
      }
    }
  }
  flagged_previous_ = out.flag_s1 || out.flag_s2;
  s1_episodes_.Step(sample.t_ns, out.flag_s1, events);
  s2_episodes_.Step(sample.t_ns, out.flag_s2, events);
  *output = out;
}

void Detector::Finish(int64_t t_ns, std::vector<AlarmEvent>* events) {
  s1_episodes_.Finish(t_ns, events);
  s2_episodes_.Finish(t_ns, events);
}

}  // namespace hotfire
