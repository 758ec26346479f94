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
              "StepInto steps alternatives 0..3 through StepWith; the redline is the last one");

DetectorOutput Detector::Step(const SampleView& sample, std::vector<AlarmEvent>* events) {
  DetectorOutput out;
  StepInto(sample, events, &out);
  return out;
}

template <typename ResidualGenerator>
[[gnu::flatten, gnu::noinline]] void Detector::StepWith(ResidualGenerator& generator, const SampleView& sample,
                                                        std::vector<AlarmEvent>* events, DetectorOutput* output) {
  const ResidualSample r = generator.Step(sample);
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
    const DeltaStep d = delta_->Step(r.residual, flagged_previous_);
    if (d.ready) {
      out.delta = d.delta;
      out.delta_at_floor = d.at_floor;
      last_delta_ = d.delta;
      if (d.calibrating || !armed_) [[unlikely]] {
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
  FinishStep(sample.t_ns, out, events, output);
}

// A switch on the alternative rather than std::visit: one predictable jump to a function that
// holds one generator's whole sample, so each kind's residual stays in registers (no merge of
// the generators' results) and each kind's path has its own register allocation.
void Detector::StepInto(const SampleView& sample, std::vector<AlarmEvent>* events, DetectorOutput* output) {
  switch (generator_.index()) {
    case 0: return StepWith(*std::get_if<0>(&generator_), sample, events, output);
    case 1: return StepWith(*std::get_if<1>(&generator_), sample, events, output);
    case 2: return StepWith(*std::get_if<2>(&generator_), sample, events, output);
    case 3: return StepWith(*std::get_if<3>(&generator_), sample, events, output);
    default: return StepRedlineInto(*std::get_if<Redline>(&generator_), sample, events, output);
  }
}

void Detector::StepRedlineInto(const Redline& redline, const SampleView& sample, std::vector<AlarmEvent>* events,
                               DetectorOutput* output) {
  const DetectorOutput out = StepRedline(redline, sample);
  if (out.state == DetectorState::kInputInvalid) {
    *output = out;
    return;
  }
  FinishStep(sample.t_ns, out, events, output);
}

void Detector::FinishStep(int64_t t_ns, const DetectorOutput& out, std::vector<AlarmEvent>* events,
                          DetectorOutput* output) {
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
