#include "hotfire/formats/run_config_proto.h"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace hotfire::formats {
namespace {

namespace pb = ::hotfire::v1;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Largest magnitude safely converted to int64 (2^63 is about 9.223e18).
constexpr double kMaxInt64AsDouble = 9.2e18;

// Shortest round-trip digits in %g style ("0.0004", "1e+12"), for messages.
std::string Num(double v) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), v, std::chars_format::general);
  return std::string(buffer, result.ptr);
}

absl::Status FieldError(std::string_view path, std::string_view what) {
  return absl::InvalidArgumentError(absl::StrFormat("%s: %s", path, what));
}

absl::Status RequireName(const std::string& value, std::string_view path) {
  if (value.empty()) return FieldError(path, "is required");
  return absl::OkStatus();
}

// A Window field -> samples. Seconds become round(seconds * sample_rate_hz) and must give at least
// `minimum` samples; a length given in samples is left for the core to range-check.
absl::StatusOr<int64_t> WindowSamples(bool present, const pb::Window& window, int64_t default_samples,
                                      int64_t minimum, double sample_rate_hz, std::string_view path) {
  if (!present) return default_samples;
  switch (window.length_case()) {
    case pb::Window::kSamples:
      return window.samples();
    case pb::Window::kSeconds: {
      const double seconds = window.seconds();
      if (!std::isfinite(seconds) || seconds < 0.0) {
        return FieldError(path, absl::StrCat("seconds must be finite and >= 0, got ", Num(seconds)));
      }
      if (!std::isfinite(sample_rate_hz) || sample_rate_hz <= 0.0) {
        return FieldError(path, absl::StrCat(Num(seconds), " s cannot be converted to samples: "
                                             "sample_rate_hz must be > 0, got ", Num(sample_rate_hz)));
      }
      const double product = std::round(seconds * sample_rate_hz);
      if (!(product < kMaxInt64AsDouble)) {
        return FieldError(path, absl::StrCat(Num(seconds), " s at ", Num(sample_rate_hz),
                                             " Hz is too many samples"));
      }
      const int64_t samples = static_cast<int64_t>(product);
      if (samples < minimum) {
        return FieldError(path, absl::StrCat(Num(seconds), " s at ", Num(sample_rate_hz), " Hz is ",
                                             samples, samples == 1 ? " sample" : " samples",
                                             ", must be >= ", minimum));
      }
      return samples;
    }
    case pb::Window::LENGTH_NOT_SET:
      break;
  }
  return FieldError(path, "set either samples or seconds");
}

// Seconds on the recording's clock -> ns, rounded to the nearest.
absl::StatusOr<int64_t> SecondsToNs(double seconds, std::string_view path) {
  const double ns = std::round(seconds * 1e9);
  if (!std::isfinite(seconds) || !(std::abs(ns) < kMaxInt64AsDouble)) {
    return FieldError(path, absl::StrCat("must be finite with |t| < 9.2e9 s, got ", Num(seconds)));
  }
  return static_cast<int64_t>(ns);
}

double NsToSeconds(int64_t ns) { return static_cast<double>(ns) / 1e9; }

absl::StatusOr<ChannelRole> RoleFromProto(pb::ChannelRole role, std::string_view path) {
  switch (role) {
    case pb::CHANNEL_ROLE_UNSPECIFIED: return ChannelRole::kOther;
    case pb::CHANNEL_ROLE_INLET_PRESSURE: return ChannelRole::kInletPressure;
    case pb::CHANNEL_ROLE_OUTLET_PRESSURE: return ChannelRole::kOutletPressure;
    case pb::CHANNEL_ROLE_MASS_FLOW: return ChannelRole::kMassFlow;
    case pb::CHANNEL_ROLE_TEMPERATURE: return ChannelRole::kTemperature;
    default: break;
  }
  return FieldError(path, absl::StrCat("unknown value ", static_cast<int>(role)));
}

pb::ChannelRole RoleToProto(ChannelRole role) {
  switch (role) {
    case ChannelRole::kOther: return pb::CHANNEL_ROLE_UNSPECIFIED;
    case ChannelRole::kInletPressure: return pb::CHANNEL_ROLE_INLET_PRESSURE;
    case ChannelRole::kOutletPressure: return pb::CHANNEL_ROLE_OUTLET_PRESSURE;
    case ChannelRole::kMassFlow: return pb::CHANNEL_ROLE_MASS_FLOW;
    case ChannelRole::kTemperature: return pb::CHANNEL_ROLE_TEMPERATURE;
  }
  return pb::CHANNEL_ROLE_UNSPECIFIED;
}

absl::StatusOr<ReferenceConfig> ReferenceFromProto(bool present, const pb::Reference& proto,
                                                   double rate, const std::string& path) {
  ReferenceConfig config;
  if (!present) return config;
  switch (proto.kind()) {
    case pb::REFERENCE_KIND_UNSPECIFIED:
    case pb::REFERENCE_KIND_ROLLING_MEAN: config.kind = ReferenceKind::kRollingMean; break;
    case pb::REFERENCE_KIND_CALIBRATION_MEAN: config.kind = ReferenceKind::kCalibrationMean; break;
    default:
      return FieldError(path + ".kind", absl::StrCat("unknown value ", static_cast<int>(proto.kind())));
  }
  absl::StatusOr<int64_t> window = WindowSamples(proto.has_window(), proto.window(),
                                                 config.reference_samples, 1, rate, path + ".window");
  if (!window.ok()) return window.status();
  config.reference_samples = *window;
  absl::StatusOr<int64_t> skip = WindowSamples(proto.has_skip(), proto.skip(),
                                               config.reference_skip_samples, 0, rate, path + ".skip");
  if (!skip.ok()) return skip.status();
  config.reference_skip_samples = *skip;
  return config;
}

pb::Reference ReferenceToProto(const ReferenceConfig& config) {
  pb::Reference proto;
  proto.set_kind(config.kind == ReferenceKind::kCalibrationMean ? pb::REFERENCE_KIND_CALIBRATION_MEAN
                                                                : pb::REFERENCE_KIND_ROLLING_MEAN);
  proto.mutable_window()->set_samples(config.reference_samples);
  proto.mutable_skip()->set_samples(config.reference_skip_samples);
  return proto;
}

absl::StatusOr<SignalResidualConfig> SignalFromProto(const pb::SignalResidual& proto, double rate,
                                                     const std::string& path) {
  SignalResidualConfig config;
  if (absl::Status s = RequireName(proto.channel(), path + ".channel"); !s.ok()) return s;
  config.channel = proto.channel();
  absl::StatusOr<ReferenceConfig> reference =
      ReferenceFromProto(proto.has_reference(), proto.reference(), rate, path + ".reference");
  if (!reference.ok()) return reference.status();
  config.reference = *reference;
  return config;
}

absl::StatusOr<RlsResidualConfig> RlsFromProto(const pb::RlsResidual& proto, double rate,
                                               const std::string& path) {
  RlsResidualConfig config;
  if (absl::Status s = RequireName(proto.inlet_pressure(), path + ".inlet_pressure"); !s.ok()) return s;
  if (absl::Status s = RequireName(proto.mass_flow(), path + ".mass_flow"); !s.ok()) return s;
  config.inlet_pressure = proto.inlet_pressure();
  config.outlet_pressure = proto.outlet_pressure();  // empty: the constant below
  if (proto.has_outlet_pressure_constant_pa()) {
    config.outlet_pressure_constant_pa = proto.outlet_pressure_constant_pa();
  }
  config.mass_flow = proto.mass_flow();
  if (proto.has_forgetting_factor()) config.forgetting_factor = proto.forgetting_factor();
  config.initial_c = proto.initial_c();
  if (proto.has_initial_covariance()) config.initial_covariance = proto.initial_covariance();
  if (proto.has_min_regressor()) config.min_regressor = proto.min_regressor();
  if (proto.has_max_covariance()) config.max_covariance = proto.max_covariance();
  absl::StatusOr<ReferenceConfig> reference =
      ReferenceFromProto(proto.has_reference(), proto.reference(), rate, path + ".reference");
  if (!reference.ok()) return reference.status();
  config.reference = *reference;
  return config;
}

absl::StatusOr<EkfResidualConfig> EkfFromProto(const pb::EkfResidual& proto, double rate,
                                               const std::string& path) {
  EkfResidualConfig config;
  if (absl::Status s = RequireName(proto.inlet_pressure(), path + ".inlet_pressure"); !s.ok()) return s;
  if (absl::Status s = RequireName(proto.outlet_pressure(), path + ".outlet_pressure"); !s.ok()) return s;
  if (absl::Status s = RequireName(proto.mass_flow(), path + ".mass_flow"); !s.ok()) return s;
  config.inlet_pressure = proto.inlet_pressure();
  config.outlet_pressure = proto.outlet_pressure();
  config.mass_flow = proto.mass_flow();
  config.b = proto.b();
  config.initial_d = proto.initial_d();
  config.min_regressor = proto.min_regressor();
  if (proto.has_initial_p2_std_pa()) config.initial_p2_std_pa = proto.initial_p2_std_pa();
  if (proto.has_initial_d_relative_std()) config.initial_d_relative_std = proto.initial_d_relative_std();
  if (proto.has_inlet_pressure_noise_pa()) config.inlet_pressure_noise_pa = proto.inlet_pressure_noise_pa();
  if (proto.has_mass_flow_noise_kg_s()) config.mass_flow_noise_kg_s = proto.mass_flow_noise_kg_s();
  if (proto.has_outlet_pressure_noise_pa()) config.outlet_pressure_noise_pa = proto.outlet_pressure_noise_pa();
  if (proto.has_p2_process_noise_pa()) config.p2_process_noise_pa = proto.p2_process_noise_pa();
  if (proto.has_d_relative_random_walk()) config.d_relative_random_walk = proto.d_relative_random_walk();
  if (proto.has_substeps()) config.substeps = proto.substeps();
  switch (proto.residual()) {
    case pb::EKF_RESIDUAL_KIND_UNSPECIFIED:
    case pb::EKF_RESIDUAL_KIND_PREDICTION_MINUS_MEASUREMENT:
      config.residual = EkfResidualKind::kPredictionMinusMeasurement;
      break;
    case pb::EKF_RESIDUAL_KIND_NORMALIZED_INNOVATION:
      config.residual = EkfResidualKind::kNormalizedInnovation;
      break;
    case pb::EKF_RESIDUAL_KIND_PARAMETER_DEVIATION:
      config.residual = EkfResidualKind::kParameterDeviation;
      break;
    default:
      return FieldError(path + ".residual",
                        absl::StrCat("unknown value ", static_cast<int>(proto.residual())));
  }
  absl::StatusOr<ReferenceConfig> reference =
      ReferenceFromProto(proto.has_reference(), proto.reference(), rate, path + ".reference");
  if (!reference.ok()) return reference.status();
  config.reference = *reference;
  return config;
}

absl::StatusOr<MultivariateResidualConfig> MultivariateFromProto(const pb::MultivariateResidual& proto, double rate,
                                                                 const std::string& path) {
  MultivariateResidualConfig config;
  if (proto.channels_size() == 0) return FieldError(path + ".channels", "is required");
  for (int i = 0; i < proto.channels_size(); ++i) {
    if (absl::Status s = RequireName(proto.channels(i), absl::StrCat(path, ".channels[", i, "]")); !s.ok()) return s;
    config.channels.push_back(proto.channels(i));
  }
  switch (proto.method()) {
    case pb::MULTIVARIATE_METHOD_UNSPECIFIED:
    case pb::MULTIVARIATE_METHOD_REGRESSION: config.method = MultivariateMethod::kRegression; break;
    case pb::MULTIVARIATE_METHOD_PCA_SPE: config.method = MultivariateMethod::kPcaSpe; break;
    default:
      return FieldError(path + ".method", absl::StrCat("unknown value ", static_cast<int>(proto.method())));
  }
  config.target = proto.target();
  absl::StatusOr<int64_t> calibration = WindowSamples(proto.has_calibration(), proto.calibration(),
                                                      config.calibration_samples, 1, rate, path + ".calibration");
  if (!calibration.ok()) return calibration.status();
  config.calibration_samples = *calibration;
  absl::StatusOr<int64_t> skip =
      WindowSamples(proto.has_skip(), proto.skip(), config.calibration_skip_samples, 0, rate, path + ".skip");
  if (!skip.ok()) return skip.status();
  config.calibration_skip_samples = *skip;
  if (proto.has_ridge()) config.ridge = proto.ridge();
  if (proto.has_variance_fraction()) config.variance_fraction = proto.variance_fraction();
  if (proto.has_update_forgetting_factor()) config.update_forgetting_factor = proto.update_forgetting_factor();
  return config;
}

absl::StatusOr<GroupConfig> GroupFromProto(const pb::Group& proto, double rate, const std::string& path) {
  GroupConfig config;
  for (int i = 0; i < proto.members_size(); ++i) {
    if (absl::Status s = RequireName(proto.members(i), absl::StrCat(path, ".members[", i, "]")); !s.ok()) return s;
    config.members.push_back(proto.members(i));
  }
  if (proto.has_k()) config.k = proto.k();
  absl::StatusOr<int64_t> coincidence = WindowSamples(proto.has_coincidence(), proto.coincidence(),
                                                      config.coincidence_samples, 1, rate, path + ".coincidence");
  if (!coincidence.ok()) return coincidence.status();
  config.coincidence_samples = *coincidence;
  return config;
}

absl::StatusOr<FaultHoldConfig> HoldFromProto(bool present, const pb::Hold& proto, double rate,
                                              const std::string& path) {
  FaultHoldConfig config;
  if (!present) return config;
  config.enabled = proto.enabled();
  if (proto.has_sum_fraction()) config.sum_fraction = proto.sum_fraction();
  absl::StatusOr<int64_t> max_hold = WindowSamples(proto.has_max_hold(), proto.max_hold(), config.max_hold_samples,
                                                   0, rate, path + ".max_hold");
  if (!max_hold.ok()) return max_hold.status();
  config.max_hold_samples = *max_hold;
  absl::StatusOr<int64_t> settle =
      WindowSamples(proto.has_settle(), proto.settle(), config.settle_samples, 0, rate, path + ".settle");
  if (!settle.ok()) return settle.status();
  config.settle_samples = *settle;
  if (proto.has_release_fraction()) config.release_fraction = proto.release_fraction();
  return config;
}

absl::StatusOr<DeltaConfig> DeltaFromProto(bool present, const pb::Delta& proto, double rate,
                                           const std::string& path) {
  DeltaConfig config;
  if (!present) return config;
  switch (proto.method()) {
    case pb::DELTA_METHOD_UNSPECIFIED:
    case pb::DELTA_METHOD_STANDARD_DEVIATION: config.method = DeltaMethod::kStandardDeviation; break;
    case pb::DELTA_METHOD_MAX_ABS: config.method = DeltaMethod::kMaxAbs; break;
    case pb::DELTA_METHOD_FIXED: config.method = DeltaMethod::kFixed; break;
    default:
      return FieldError(path + ".method", absl::StrCat("unknown value ", static_cast<int>(proto.method())));
  }
  // Minimums of the windows, as the core checks them: theta >= 2 (a deviation needs two samples).
  struct WindowField {
    bool present;
    const pb::Window& window;
    int64_t* samples;
    int64_t minimum;
    const char* name;
  };
  const WindowField windows[] = {
      {proto.has_theta(), proto.theta(), &config.theta_samples, 2, "theta"},
      {proto.has_guard(), proto.guard(), &config.guard_samples, 0, "guard"},
      {proto.has_holdoff(), proto.holdoff(), &config.holdoff_samples, 0, "holdoff"},
      {proto.has_calibration(), proto.calibration(), &config.calibration_samples, 0, "calibration"},
  };
  for (const WindowField& field : windows) {
    absl::StatusOr<int64_t> samples = WindowSamples(field.present, field.window, *field.samples,
                                                    field.minimum, rate, path + "." + field.name);
    if (!samples.ok()) return samples.status();
    *field.samples = *samples;
  }
  if (proto.has_t_det()) config.t_det = proto.t_det();
  if (proto.has_alpha()) config.alpha = proto.alpha();
  config.fixed_delta = proto.fixed_delta();
  config.floor = proto.floor();
  config.freeze_while_flagged = proto.freeze_while_flagged();
  return config;
}

pb::Delta DeltaToProto(const DeltaConfig& config) {
  pb::Delta proto;
  switch (config.method) {
    case DeltaMethod::kStandardDeviation: proto.set_method(pb::DELTA_METHOD_STANDARD_DEVIATION); break;
    case DeltaMethod::kMaxAbs: proto.set_method(pb::DELTA_METHOD_MAX_ABS); break;
    case DeltaMethod::kFixed: proto.set_method(pb::DELTA_METHOD_FIXED); break;
  }
  proto.mutable_theta()->set_samples(config.theta_samples);
  proto.set_t_det(config.t_det);
  proto.set_alpha(config.alpha);
  proto.set_fixed_delta(config.fixed_delta);
  proto.mutable_guard()->set_samples(config.guard_samples);
  proto.set_floor(config.floor);
  proto.set_freeze_while_flagged(config.freeze_while_flagged);
  proto.mutable_holdoff()->set_samples(config.holdoff_samples);
  proto.mutable_calibration()->set_samples(config.calibration_samples);
  return proto;
}

absl::StatusOr<DetectorConfig> DetectorFromProto(const pb::Detector& proto, double rate,
                                                 const std::string& path) {
  DetectorConfig config;
  if (absl::Status s = RequireName(proto.name(), path + ".name"); !s.ok()) return s;
  config.name = proto.name();
  switch (proto.kind_case()) {
    case pb::Detector::kSignal: {
      absl::StatusOr<SignalResidualConfig> kind = SignalFromProto(proto.signal(), rate, path + ".signal");
      if (!kind.ok()) return kind.status();
      config.kind = *std::move(kind);
      break;
    }
    case pb::Detector::kPassthrough: {
      if (absl::Status s = RequireName(proto.passthrough().channel(), path + ".passthrough.channel");
          !s.ok()) {
        return s;
      }
      config.kind = PassthroughResidualConfig{proto.passthrough().channel()};
      break;
    }
    case pb::Detector::kRls: {
      absl::StatusOr<RlsResidualConfig> kind = RlsFromProto(proto.rls(), rate, path + ".rls");
      if (!kind.ok()) return kind.status();
      config.kind = *std::move(kind);
      break;
    }
    case pb::Detector::kEkf: {
      absl::StatusOr<EkfResidualConfig> kind = EkfFromProto(proto.ekf(), rate, path + ".ekf");
      if (!kind.ok()) return kind.status();
      config.kind = *std::move(kind);
      break;
    }
    case pb::Detector::kRedline: {
      const pb::Redline& redline = proto.redline();
      if (absl::Status s = RequireName(redline.channel(), path + ".redline.channel"); !s.ok()) return s;
      config.kind = RedlineConfig{redline.channel(), redline.has_low() ? redline.low() : kNaN,
                                  redline.has_high() ? redline.high() : kNaN};
      break;
    }
    case pb::Detector::kMultivariate: {
      absl::StatusOr<MultivariateResidualConfig> kind =
          MultivariateFromProto(proto.multivariate(), rate, path + ".multivariate");
      if (!kind.ok()) return kind.status();
      config.kind = *std::move(kind);
      break;
    }
    case pb::Detector::kGroup: {
      absl::StatusOr<GroupConfig> kind = GroupFromProto(proto.group(), rate, path + ".group");
      if (!kind.ok()) return kind.status();
      config.kind = *std::move(kind);
      break;
    }
    case pb::Detector::KIND_NOT_SET:
      return FieldError(path, "set one of signal, passthrough, rls, ekf, redline, multivariate, group");
  }
  absl::StatusOr<FaultHoldConfig> hold = HoldFromProto(proto.has_hold(), proto.hold(), rate, path + ".hold");
  if (!hold.ok()) return hold.status();
  config.hold = *hold;
  absl::StatusOr<int64_t> settle = WindowSamples(proto.has_arming_settle(), proto.arming_settle(),
                                                 config.arming_settle_samples, 0, rate, path + ".arming_settle");
  if (!settle.ok()) return settle.status();
  config.arming_settle_samples = *settle;
  absl::StatusOr<int64_t> trend =
      WindowSamples(proto.has_trend(), proto.trend(), config.trend_samples, 1, rate, path + ".trend");
  if (!trend.ok()) return trend.status();
  config.trend_samples = *trend;
  config.s1_meaning = proto.s1_meaning();
  config.s2_meaning = proto.s2_meaning();
  absl::StatusOr<DeltaConfig> delta = DeltaFromProto(proto.has_delta(), proto.delta(), rate, path + ".delta");
  if (!delta.ok()) return delta.status();
  config.delta = *delta;
  if (proto.has_cusum()) {
    const pb::Cusum& cusum = proto.cusum();
    if (cusum.has_threshold_factor()) {
      // Checked here, by the name people write (the engine's CusumConfig calls it lambda).
      if (!(std::isfinite(cusum.threshold_factor()) && cusum.threshold_factor() > 0)) {
        return absl::InvalidArgumentError(absl::StrCat(path, ".cusum.threshold_factor: must be > 0 and finite, got ",
                                                       cusum.threshold_factor()));
      }
      config.cusum.lambda = cusum.threshold_factor();
    }
    config.cusum.restart_after_detection = cusum.restart_after_detection();
    absl::StatusOr<int64_t> gap = SecondsToNs(cusum.episode_merge_gap_s(), path + ".cusum.episode_merge_gap_s");
    if (!gap.ok()) return gap.status();
    config.cusum.episode_merge_gap_ns = *gap;
    config.cusum.target_false_alarms_per_hour = cusum.target_false_alarms_per_hour();
    config.cusum.sum_cap = cusum.sum_cap();
    if (cusum.has_residual_variance_ratio()) config.cusum.residual_variance_ratio = cusum.residual_variance_ratio();
    absl::StatusOr<int64_t> guard =
        WindowSamples(cusum.has_variance_guard(), cusum.variance_guard(), config.cusum.variance_guard_samples, 0, rate,
                      path + ".cusum.variance_guard");
    if (!guard.ok()) return guard.status();
    config.cusum.variance_guard_samples = *guard;
  }
  return config;
}

// Fills the oneof from the variant.
struct KindToProto {
  pb::Detector* proto;
  void operator()(const MultivariateResidualConfig& c) const {
    pb::MultivariateResidual* p = proto->mutable_multivariate();
    for (const std::string& channel : c.channels) p->add_channels(channel);
    p->set_method(c.method == MultivariateMethod::kPcaSpe ? pb::MULTIVARIATE_METHOD_PCA_SPE
                                                          : pb::MULTIVARIATE_METHOD_REGRESSION);
    p->set_target(c.target);
    p->mutable_calibration()->set_samples(c.calibration_samples);
    p->mutable_skip()->set_samples(c.calibration_skip_samples);
    p->set_ridge(c.ridge);
    p->set_variance_fraction(c.variance_fraction);
    p->set_update_forgetting_factor(c.update_forgetting_factor);
  }
  void operator()(const GroupConfig& c) const {
    pb::Group* p = proto->mutable_group();
    for (const std::string& member : c.members) p->add_members(member);
    p->set_k(c.k);
    p->mutable_coincidence()->set_samples(c.coincidence_samples);
  }
  void operator()(const SignalResidualConfig& c) const {
    pb::SignalResidual* p = proto->mutable_signal();
    p->set_channel(c.channel);
    *p->mutable_reference() = ReferenceToProto(c.reference);
  }
  void operator()(const PassthroughResidualConfig& c) const {
    proto->mutable_passthrough()->set_channel(c.channel);
  }
  void operator()(const RlsResidualConfig& c) const {
    pb::RlsResidual* p = proto->mutable_rls();
    p->set_inlet_pressure(c.inlet_pressure);
    p->set_outlet_pressure(c.outlet_pressure);
    p->set_outlet_pressure_constant_pa(c.outlet_pressure_constant_pa);
    p->set_mass_flow(c.mass_flow);
    p->set_forgetting_factor(c.forgetting_factor);
    p->set_initial_c(c.initial_c);
    p->set_initial_covariance(c.initial_covariance);
    p->set_min_regressor(c.min_regressor);
    p->set_max_covariance(c.max_covariance);
    *p->mutable_reference() = ReferenceToProto(c.reference);
  }
  void operator()(const EkfResidualConfig& c) const {
    pb::EkfResidual* p = proto->mutable_ekf();
    p->set_inlet_pressure(c.inlet_pressure);
    p->set_outlet_pressure(c.outlet_pressure);
    p->set_mass_flow(c.mass_flow);
    p->set_b(c.b);
    p->set_initial_d(c.initial_d);
    p->set_min_regressor(c.min_regressor);
    p->set_initial_p2_std_pa(c.initial_p2_std_pa);
    p->set_initial_d_relative_std(c.initial_d_relative_std);
    p->set_inlet_pressure_noise_pa(c.inlet_pressure_noise_pa);
    p->set_mass_flow_noise_kg_s(c.mass_flow_noise_kg_s);
    p->set_outlet_pressure_noise_pa(c.outlet_pressure_noise_pa);
    p->set_p2_process_noise_pa(c.p2_process_noise_pa);
    p->set_d_relative_random_walk(c.d_relative_random_walk);
    p->set_substeps(c.substeps);
    switch (c.residual) {
      case EkfResidualKind::kPredictionMinusMeasurement:
        p->set_residual(pb::EKF_RESIDUAL_KIND_PREDICTION_MINUS_MEASUREMENT);
        break;
      case EkfResidualKind::kNormalizedInnovation:
        p->set_residual(pb::EKF_RESIDUAL_KIND_NORMALIZED_INNOVATION);
        break;
      case EkfResidualKind::kParameterDeviation:
        p->set_residual(pb::EKF_RESIDUAL_KIND_PARAMETER_DEVIATION);
        break;
    }
    *p->mutable_reference() = ReferenceToProto(c.reference);
  }
  void operator()(const RedlineConfig& c) const {
    pb::Redline* p = proto->mutable_redline();
    p->set_channel(c.channel);
    if (!std::isnan(c.low)) p->set_low(c.low);
    if (!std::isnan(c.high)) p->set_high(c.high);
  }
};

}  // namespace

absl::StatusOr<RunConfig> RunConfigFromProto(const pb::RunConfig& proto) {
  RunConfig config;
  config.run_id = proto.run_id();
  if (proto.has_sample_rate_hz()) config.sample_rate_hz = proto.sample_rate_hz();
  if (proto.has_ambient_pressure_pa()) config.ambient_pressure_pa = proto.ambient_pressure_pa();
  const double rate = config.sample_rate_hz;

  config.channels.reserve(proto.channels_size());
  for (int i = 0; i < proto.channels_size(); ++i) {
    const pb::Channel& channel = proto.channels(i);
    const std::string path = absl::StrCat("channels[", i, "]");
    if (absl::Status s = RequireName(channel.name(), path + ".name"); !s.ok()) return s;
    absl::StatusOr<ChannelRole> role = RoleFromProto(channel.role(), path + ".role");
    if (!role.ok()) return role.status();
    config.channels.push_back(ChannelConfig{channel.name(), channel.unit(), channel.gauge(), *role});
  }
  config.detectors.reserve(proto.detectors_size());
  for (int i = 0; i < proto.detectors_size(); ++i) {
    absl::StatusOr<DetectorConfig> detector =
        DetectorFromProto(proto.detectors(i), rate, absl::StrCat("detectors[", i, "]"));
    if (!detector.ok()) return detector.status();
    config.detectors.push_back(*std::move(detector));
  }
  config.arming.reserve(proto.arming_size());
  for (int i = 0; i < proto.arming_size(); ++i) {
    const pb::ArmingCommand& command = proto.arming(i);
    absl::StatusOr<int64_t> t_ns = SecondsToNs(command.t_s(), absl::StrCat("arming[", i, "].t_s"));
    if (!t_ns.ok()) return t_ns.status();
    config.arming.push_back(
        ArmingCommand{*t_ns, command.detector(), command.has_armed() ? command.armed() : true});
  }
  return config;
}

pb::RunConfig RunConfigToProto(const RunConfig& config) {
  pb::RunConfig proto;
  proto.set_run_id(config.run_id);
  proto.set_sample_rate_hz(config.sample_rate_hz);
  proto.set_ambient_pressure_pa(config.ambient_pressure_pa);
  for (const ChannelConfig& channel : config.channels) {
    pb::Channel* p = proto.add_channels();
    p->set_name(channel.name);
    p->set_unit(channel.unit);
    p->set_gauge(channel.gauge);
    p->set_role(RoleToProto(channel.role));
  }
  for (const DetectorConfig& detector : config.detectors) {
    pb::Detector* p = proto.add_detectors();
    p->set_name(detector.name);
    std::visit(KindToProto{p}, detector.kind);
    *p->mutable_delta() = DeltaToProto(detector.delta);
    pb::Cusum* cusum = p->mutable_cusum();
    cusum->set_threshold_factor(detector.cusum.lambda);
    cusum->set_restart_after_detection(detector.cusum.restart_after_detection);
    cusum->set_episode_merge_gap_s(NsToSeconds(detector.cusum.episode_merge_gap_ns));
    cusum->set_target_false_alarms_per_hour(detector.cusum.target_false_alarms_per_hour);
    cusum->set_sum_cap(detector.cusum.sum_cap);
    cusum->set_residual_variance_ratio(detector.cusum.residual_variance_ratio);
    if (detector.cusum.variance_guard_samples != 0) {
      cusum->mutable_variance_guard()->set_samples(detector.cusum.variance_guard_samples);
    }
    if (detector.arming_settle_samples != 0) p->mutable_arming_settle()->set_samples(detector.arming_settle_samples);
    if (detector.trend_samples != 0) p->mutable_trend()->set_samples(detector.trend_samples);
    if (detector.hold.enabled || detector.hold.max_hold_samples != 0 ||
        detector.hold.settle_samples != FaultHoldConfig{}.settle_samples ||
        detector.hold.release_fraction != FaultHoldConfig{}.release_fraction) {
      pb::Hold* hold = p->mutable_hold();
      hold->set_enabled(detector.hold.enabled);
      hold->set_sum_fraction(detector.hold.sum_fraction);
      hold->mutable_max_hold()->set_samples(detector.hold.max_hold_samples);
      hold->mutable_settle()->set_samples(detector.hold.settle_samples);
      hold->set_release_fraction(detector.hold.release_fraction);
    }
    p->set_s1_meaning(detector.s1_meaning);
    p->set_s2_meaning(detector.s2_meaning);
  }
  for (const ArmingCommand& command : config.arming) {
    pb::ArmingCommand* p = proto.add_arming();
    p->set_t_s(NsToSeconds(command.t_ns));
    p->set_detector(command.detector);
    p->set_armed(command.armed);
  }
  return proto;
}

}  // namespace hotfire::formats
