#include "hotfire/formats/run_config_json.h"

#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "google/protobuf/util/json_util.h"
#include "hotfire/formats/auto_fields.h"
#include "hotfire/formats/legacy_json_keys.h"
#include "hotfire/formats/run_config_proto.h"
#include "hotfire/formats/text_file.h"
#include "hotfire/v1/run_config.pb.h"

namespace hotfire::formats {

absl::StatusOr<RunConfig> ParseRunConfigJson(std::string_view given_json, std::string_view source_name) {
  // Files written before v1's renames ("lambda") read as they did.
  const std::string renamed = RenameLegacyJsonKeys(given_json, kRunConfigLegacyKeys);
  const std::string_view json = renamed;
  // Values left "auto" are for `hotfire tune` to choose: say so rather than protobuf's type error.
  absl::StatusOr<StrippedConfig> stripped = StripAutoFields(json, source_name);
  if (!stripped.ok()) return stripped.status();
  if (!stripped->autos.empty()) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s: %s: \"auto\" is chosen by `hotfire tune` (docs/tuning.md): tune this configuration first, or give a "
        "value",
        source_name, stripped->autos.front().path));
  }
  hotfire::v1::RunConfig proto;
  google::protobuf::util::JsonParseOptions options;
  options.ignore_unknown_fields = false;  // a misspelt field must not silently take its default
  const auto parsed = google::protobuf::util::JsonStringToMessage(
      google::protobuf::StringPiece(json.data(), json.size()), &proto, options);
  if (!parsed.ok()) {
    const auto message = parsed.message();
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s: invalid JSON: %s", source_name, std::string_view(message.data(), message.size())));
  }
  absl::StatusOr<RunConfig> config = RunConfigFromProto(proto);
  if (!config.ok()) {
    return absl::Status(config.status().code(),
                        absl::StrFormat("%s: %s", source_name, config.status().message()));
  }
  return config;
}

absl::StatusOr<RunConfig> ReadRunConfigJson(const std::string& path) {
  absl::StatusOr<std::string> text = ReadTextFile(path);
  if (!text.ok()) return text.status();
  return ParseRunConfigJson(*text, path);
}

std::string RunConfigToJson(const RunConfig& config) {
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = true;
  options.preserve_proto_field_names = true;
  std::string json;
  // Cannot fail: the message is built here and holds no Any or unknown enum values.
  (void)google::protobuf::util::MessageToJsonString(RunConfigToProto(config), &json, options);
  return json;
}

}  // namespace hotfire::formats
