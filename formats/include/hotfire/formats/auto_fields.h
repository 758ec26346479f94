// Tuning values a person leaves for `hotfire tune` to choose, written "auto" in a run
// configuration's JSON ("t_det": "auto"), found and taken out of the text.
//
// Accepted, per detector (snake_case or lowerCamelCase, as protobuf's JSON mapping accepts):
//   delta.t_det, delta.theta, delta.alpha, delta.floor, cusum.threshold_factor (or its old key
//   cusum.lambda, legacy_json_keys.h), rls.forgetting_factor, rls.reference.window
// "auto" at another member of delta or cusum is an error naming the field; elsewhere it is left to
// the configuration's own checks (a channel may be called "auto"). A configuration with "auto" values is not a
// run configuration yet: ParseRunConfigJson refuses it, naming the first, and says to run
// `hotfire tune` (docs/tuning.md).
//
// Pure functions of their arguments: thread-safe.
#ifndef HOTFIRE_FORMATS_AUTO_FIELDS_H_
#define HOTFIRE_FORMATS_AUTO_FIELDS_H_

#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"

namespace hotfire::formats {

struct AutoField {
  int detector = 0;           // index into the configuration's detectors
  std::string detector_name;  // its name ("" if it has none)
  // tune's name of the field: t_det, theta, alpha, floor, lambda (cusum.threshold_factor, the
  // paper's λ), forgetting_factor, reference
  std::string field;
  std::string path;           // where it was, e.g. "detectors[0].delta.t_det"
};

struct StrippedConfig {
  std::string json;              // the text without the "auto" members (the text as given when there are none)
  std::vector<AutoField> autos;  // by detector, then path
};

// InvalidArgumentError "<source>: invalid JSON: ..." for text that is not JSON, and
// "<source>: <path>: \"auto\" is only for delta.t_det, ..." for an "auto" at another member of
// delta or cusum.
absl::StatusOr<StrippedConfig> StripAutoFields(std::string_view json, std::string_view source_name);

}  // namespace hotfire::formats

#endif  // HOTFIRE_FORMATS_AUTO_FIELDS_H_
