#include "hotfire/server/create_request_validation.h"

#include <cstddef>
#include <string>
#include <utility>
#include <variant>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "hotfire/config_windows.h"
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

}  // namespace

// Strings are bounded as a matter of form (INVALID_ARGUMENT); counts and windows, which cost
// memory, as quotas (RESOURCE_EXHAUSTED).
absl::Status CheckStringLength(absl::string_view value, int32_t limit, absl::string_view field,
                               absl::string_view limit_name) {
  if (static_cast<int64_t>(value.size()) <= limit) return absl::OkStatus();
  return absl::InvalidArgumentError(
      absl::StrCat(field, ": ", value.size(), " characters exceeds the limit of ", limit, " (", limit_name, ")"));
}

// Every window of the core configuration (after seconds -> samples), against max_theta_samples;
// the list of windows is the core's (config_windows.h), shared with `hotfire detect`'s memory bound.
absl::Status CheckWindows(const RunConfig& config, int64_t limit) {
  for (const ConfigWindow& window : ListWindows(config)) {
    if (absl::Status s = CheckWindow(window.samples, limit, window.field); !s.ok()) return s;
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
