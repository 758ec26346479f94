// JSON run configuration files: protobuf's JSON mapping of hotfire.v1.RunConfig
// (proto/hotfire/v1/run_config.proto, documented in docs/configuration.md), converted into the
// core structs by RunConfigFromProto (run_config_proto.h), whose conversion rules apply.
//
// Field names may be written as in the .proto (snake_case) or in lowerCamelCase; enums by name
// ("CHANNEL_ROLE_OUTLET_PRESSURE"); int64 as a number or a string. Unknown fields are errors. The
// keys of before v1's renames are accepted too (cusum "lambda" for "threshold_factor":
// legacy_json_keys.h); RunConfigToJson writes the current names.
//
// Errors are InvalidArgumentError prefixed with the source name: a JSON error gives what protobuf
// says ("run.json: invalid JSON: ... Cannot find field ... bogus"), a conversion error the field
// path ("run.json: detectors[1].delta.theta: ..."). ReadRunConfigJson: NotFoundError naming the
// path for a missing file. No protobuf types here, so callers need not link hotfire::proto.
// Thread-compatible functions.
#ifndef HOTFIRE_FORMATS_RUN_CONFIG_JSON_H_
#define HOTFIRE_FORMATS_RUN_CONFIG_JSON_H_

#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "hotfire/run_config.h"

namespace hotfire::formats {

absl::StatusOr<RunConfig> ParseRunConfigJson(std::string_view json, std::string_view source_name);
absl::StatusOr<RunConfig> ReadRunConfigJson(const std::string& path);

// The configuration as pretty-printed JSON with the .proto field names (RunConfigToProto's form:
// every field explicit, windows in samples), e.g. to print the effective configuration.
std::string RunConfigToJson(const RunConfig& config);

}  // namespace hotfire::formats

#endif  // HOTFIRE_FORMATS_RUN_CONFIG_JSON_H_
