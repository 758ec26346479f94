#include "hotfire/tune/tuned_config.h"

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "google/protobuf/util/json_util.h"
#include "hotfire/formats/legacy_json_keys.h"
#include "hotfire/formats/run_config_json.h"
#include "hotfire/run_monitor.h"
#include "hotfire/v1/run_config.pb.h"

namespace hotfire::tune {
namespace {

hotfire::v1::DeltaMethod MethodToProto(DeltaMethod method) {
  switch (method) {
    case DeltaMethod::kStandardDeviation:
      return hotfire::v1::DELTA_METHOD_STANDARD_DEVIATION;
    case DeltaMethod::kMaxAbs:
      return hotfire::v1::DELTA_METHOD_MAX_ABS;
    case DeltaMethod::kFixed:
      return hotfire::v1::DELTA_METHOD_FIXED;
  }
  return hotfire::v1::DELTA_METHOD_STANDARD_DEVIATION;
}

}  // namespace

absl::StatusOr<std::string> TunedConfigJson(std::string_view base_json, std::string_view source_name,
                                            const TuneResult& result) {
  hotfire::v1::RunConfig proto;
  google::protobuf::util::JsonParseOptions parse;
  parse.ignore_unknown_fields = false;
  // A base written with the keys of before v1's renames comes out with the current ones.
  const std::string renamed = formats::RenameLegacyJsonKeys(base_json, formats::kRunConfigLegacyKeys);
  const auto parsed = google::protobuf::util::JsonStringToMessage(
      google::protobuf::StringPiece(renamed.data(), renamed.size()), &proto, parse);
  if (!parsed.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(
        std::string(source_name), ": invalid JSON: ", std::string(parsed.message().data(), parsed.message().size())));
  }
  for (const DetectorTuning& t : result.detectors) {
    if (!t.tuned) continue;
    if (t.index < 0 || t.index >= proto.detectors_size() || proto.detectors(t.index).name() != t.name) {
      return absl::InvalidArgumentError(absl::StrCat(std::string(source_name), ": detectors[", t.index, "] is not '",
                                                     t.name, "' (another base configuration?)"));
    }
    hotfire::v1::Detector* d = proto.mutable_detectors(t.index);
    hotfire::v1::Delta* delta = d->mutable_delta();
    delta->set_method(MethodToProto(t.delta.method));
    delta->set_t_det(t.delta.t_det);
    delta->mutable_theta()->set_samples(t.delta.theta_samples);
    delta->set_alpha(t.delta.alpha);
    delta->set_floor(t.delta.floor);
    d->mutable_cusum()->set_threshold_factor(t.cusum.lambda);
    // The chosen lambda already meets the target on these data and in theory; a run-time target
    // left in would replace it by the white-noise theory's lambda (RunMonitor).
    d->mutable_cusum()->clear_target_false_alarms_per_hour();
    if (d->has_rls()) {
      if (t.forgetting_factor) d->mutable_rls()->set_forgetting_factor(*t.forgetting_factor);
      if (t.reference_samples)
        d->mutable_rls()->mutable_reference()->mutable_window()->set_samples(*t.reference_samples);
    }
  }
  google::protobuf::util::JsonPrintOptions print;
  print.add_whitespace = true;
  print.preserve_proto_field_names = true;
  std::string json;
  (void)google::protobuf::util::MessageToJsonString(proto, &json, print);
  // Loadable by `hotfire detect`: parse it back and build the monitor.
  absl::StatusOr<RunConfig> loaded = formats::ParseRunConfigJson(json, "tuned configuration");
  if (!loaded.ok()) return absl::InternalError(loaded.status().message());
  absl::StatusOr<RunMonitor> monitor = RunMonitor::Create(*loaded);
  if (!monitor.ok()) return absl::InternalError(absl::StrCat("tuned configuration: ", monitor.status().message()));
  return json;
}

}  // namespace hotfire::tune
