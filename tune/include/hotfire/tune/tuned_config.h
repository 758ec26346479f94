// The tuned run configuration: the base configuration's JSON with the chosen values written into
// its CUSUM detectors, so every other field the user wrote (channels, arming, names, meanings,
// model parameters) stays as given. Through protobuf's JSON mapping of hotfire.v1.RunConfig
// (formats/run_config_json.h): windows are written in samples, the output is pretty-printed with
// the .proto field names, and it is checked by loading it back (ParseRunConfigJson) and creating
// a RunMonitor from it, as `hotfire detect` will.
//
// Written per tuned detector: delta.method (standard deviation unless kept), delta.t_det,
// delta.theta, delta.alpha, delta.floor, cusum.lambda; for RLS rls.forgetting_factor and
// rls.reference.window. Skipped and refused detectors are left as they were.
//
// Pure function; thread-compatible.
#ifndef HOTFIRE_TUNE_TUNED_CONFIG_H_
#define HOTFIRE_TUNE_TUNED_CONFIG_H_

#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "hotfire/tune/tuner.h"

namespace hotfire::tune {

// InvalidArgumentError prefixed with `source_name` for base JSON that does not parse, or
// InternalError when the tuned configuration does not load back (a bug).
absl::StatusOr<std::string> TunedConfigJson(std::string_view base_json, std::string_view source_name,
                                            const TuneResult& result);

}  // namespace hotfire::tune

#endif  // HOTFIRE_TUNE_TUNED_CONFIG_H_
