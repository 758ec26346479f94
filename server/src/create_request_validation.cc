#include "hotfire/server/create_request_validation.h"

#include <cstddef>
#include <string>
#include <utility>
#include <variant>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "hotfire/detector_kind.h"
#include "hotfire/formats/run_config_proto.h"

namespace hotfire::server {
namespace {

bool RunIdChar(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '.' ||
         c == ':' || c == '-';
}

absl::Status CheckCount(int64_t count, int64_t limit, absl::string_view field, absl::string_view limit_name) {
  if (count <= limit) return absl::OkStatus();
  return absl::ResourceExhaustedError(
      absl::StrCat(field, ": ", count, " exceeds the limit of ", limit, " (", limit_name, ")"));
}

absl::Status CheckWindow(int64_t samples, int64_t limit, absl::string_view field) {
  if (samples <= limit) return absl::OkStatus();
  return absl::ResourceExhaustedError(
      absl::StrCat(field, ": ", samples, " samples exceeds the limit of ", limit, " (max_theta_samples)"));
}

absl::Status CheckReference(const ReferenceConfig& reference, int64_t limit, const std::string& field) {
  if (absl::Status s = CheckWindow(reference.reference_samples, limit, field + ".window"); !s.ok()) return s;
  return CheckWindow(reference.reference_skip_samples, limit, field + ".skip");
}

}  // namespace

// Strings are bounded as a matter of form (INVALID_ARGUMENT); counts and windows, which cost
// memory, as quotas (RESOURCE_EXHAUSTED).
absl::Status CheckStringLength(absl::string_view value, int32_t limit, absl::string_view field,
                               absl::string_view limit_name) {
  if (static_cast<int64_t>(value.size()) <= limit) return absl::OkStatus();
  return absl::InvalidArgumentError(
      absl::StrCat(field, ": ", value.size(), " characters exceeds the limit of ", limit, " (", limit_name, ")"));
}

// Every window of the core configuration (after seconds -> samples), against max_theta_samples.
absl::Status CheckWindows(const RunConfig& config, int64_t limit) {
  for (size_t i = 0; i < config.detectors.size(); ++i) {
    const DetectorConfig& detector = config.detectors[i];
    const std::string field = absl::StrCat("detectors[", i, "]");
    const ReferenceConfig* reference = nullptr;
    std::string reference_field;
    if (const auto* signal = std::get_if<SignalResidualConfig>(&detector.kind)) {
      reference = &signal->reference;
      reference_field = field + ".signal.reference";
    } else if (const auto* rls = std::get_if<RlsResidualConfig>(&detector.kind)) {
      reference = &rls->reference;
      reference_field = field + ".rls.reference";
    } else if (const auto* ekf = std::get_if<EkfResidualConfig>(&detector.kind)) {
      reference = &ekf->reference;
      reference_field = field + ".ekf.reference";
    }
    if (reference != nullptr) {
      if (absl::Status s = CheckReference(*reference, limit, reference_field); !s.ok()) return s;
    }
    if (const auto* model = std::get_if<MultivariateResidualConfig>(&detector.kind)) {
      if (absl::Status s = CheckWindow(model->calibration_samples, limit, field + ".multivariate.calibration");
          !s.ok()) {
        return s;
      }
      if (absl::Status s = CheckWindow(model->calibration_skip_samples, limit, field + ".multivariate.skip"); !s.ok()) {
        return s;
      }
    }
    if (const auto* group = std::get_if<GroupConfig>(&detector.kind)) {
      if (absl::Status s = CheckWindow(group->coincidence_samples, limit, field + ".group.coincidence"); !s.ok()) {
        return s;
      }
    }
    if (absl::Status s = CheckWindow(detector.hold.max_hold_samples, limit, field + ".hold.max_hold"); !s.ok()) {
      return s;
    }
    if (!UsesCusum(KindOf(detector))) continue;  // no delta
    const DeltaConfig& delta = detector.delta;
    const std::pair<int64_t, const char*> windows[] = {{delta.theta_samples, ".delta.theta"},
                                                       {delta.guard_samples, ".delta.guard"},
                                                       {delta.holdoff_samples, ".delta.holdoff"},
                                                       {delta.calibration_samples, ".delta.calibration"}};
    for (const auto& [samples, name] : windows) {
      if (absl::Status s = CheckWindow(samples, limit, field + name); !s.ok()) return s;
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<RunConfig> ValidateCreateRequest(const v1::CreateSessionRequest& request, const SessionLimits& limits) {
  const std::string& run_id = request.run_id();
  if (run_id.empty()) return absl::InvalidArgumentError("run_id: is required");
  if (absl::Status s = CheckStringLength(run_id, limits.max_run_id_length, "run_id", "max_run_id_length"); !s.ok())
    return s;
  for (size_t i = 0; i < run_id.size(); ++i) {
    if (!RunIdChar(run_id[i])) {
      return absl::InvalidArgumentError(
          absl::StrFormat("run_id: character %d (0x%02x) is not allowed; run ids use [A-Za-z0-9_.:-]", i,
                          static_cast<unsigned char>(run_id[i])));
    }
  }
  const v1::RunConfig& proto = request.config();
  if (!proto.run_id().empty() && proto.run_id() != run_id) {
    return absl::InvalidArgumentError(absl::StrCat("config.run_id: '",
                                                   proto.run_id().substr(0, limits.max_run_id_length),
                                                   "' differs from run_id '", run_id, "'"));
  }
  const v1::RunRecord& record = request.record();
  if (absl::Status s = CheckStringLength(record.bench(), limits.max_string_length, "record.bench", "max_string_length");
      !s.ok()) {
    return s;
  }
  if (absl::Status s = CheckStringLength(record.operator_name(), limits.max_string_length, "record.operator_name",
                                         "max_string_length");
      !s.ok()) {
    return s;
  }
  if (absl::Status s = CheckStringLength(record.description(), limits.max_description_length, "record.description",
                                         "max_description_length");
      !s.ok()) {
    return s;
  }
  if (absl::Status s = CheckCount(proto.channels_size(), limits.max_channels, "channels", "max_channels"); !s.ok()) {
    return s;
  }
  for (int i = 0; i < proto.channels_size(); ++i) {
    const std::string field = absl::StrCat("channels[", i, "]");
    if (absl::Status s =
            CheckStringLength(proto.channels(i).name(), limits.max_string_length, field + ".name", "max_string_length");
        !s.ok()) {
      return s;
    }
    if (absl::Status s =
            CheckStringLength(proto.channels(i).unit(), limits.max_string_length, field + ".unit", "max_string_length");
        !s.ok()) {
      return s;
    }
  }
  if (absl::Status s = CheckCount(proto.detectors_size(), limits.max_detectors, "detectors", "max_detectors");
      !s.ok()) {
    return s;
  }
  if (absl::Status s = CheckCount(proto.arming_size(), limits.max_arming_commands, "arming", "max_arming_commands");
      !s.ok()) {
    return s;
  }
  absl::StatusOr<RunConfig> core = formats::RunConfigFromProto(proto);
  if (!core.ok()) return core.status();
  if (core->run_id.empty()) core->run_id = run_id;
  // Before RunMonitor::Create, which allocates the windows.
  if (absl::Status s = CheckWindows(*core, limits.max_theta_samples); !s.ok()) return s;
  return core;
}

}  // namespace hotfire::server
