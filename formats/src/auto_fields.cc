#include "hotfire/formats/auto_fields.h"

#include <algorithm>
#include <string>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "google/protobuf/struct.pb.h"
#include "google/protobuf/util/json_util.h"

namespace hotfire::formats {
namespace {

namespace pbuf = ::google::protobuf;

constexpr char kAccepted[] =
    "delta.t_det, delta.theta, delta.alpha, delta.floor, cusum.threshold_factor, rls.forgetting_factor and "
    "rls.reference.window";

bool IsAuto(const pbuf::Value& value) {
  return value.kind_case() == pbuf::Value::kStringValue && value.string_value() == "auto";
}

// The tune field of `key` inside `section` ("delta", "cusum", "rls", "rls.reference"), or "".
std::string TuneField(const std::string& section, const std::string& key) {
  if (section == "delta") {
    if (key == "t_det" || key == "tDet") return "t_det";
    if (key == "theta") return "theta";
    if (key == "alpha") return "alpha";
    if (key == "floor") return "floor";
  }
  // The key before v1's rename too: `hotfire tune` strips "auto" from the text as given.
  if (section == "cusum" && (key == "threshold_factor" || key == "thresholdFactor" || key == "lambda")) return "lambda";
  if (section == "rls" && (key == "forgetting_factor" || key == "forgettingFactor")) return "forgetting_factor";
  if (section == "rls.reference" && key == "window") return "reference";
  return "";
}

// Takes the accepted "auto" members out of `object` (a detector's section); reports any other.
absl::Status StripSection(pbuf::Struct& object, const std::string& section, const std::string& path, int detector,
                          const std::string& name, std::vector<AutoField>* autos) {
  auto& fields = *object.mutable_fields();
  for (auto it = fields.begin(); it != fields.end();) {
    const std::string key = it->first;
    const std::string here = absl::StrCat(path, ".", key);
    if (IsAuto(it->second)) {
      const std::string field = TuneField(section, key);
      // delta and cusum hold numbers and enums only; an "auto" among rls's channel names may be a
      // channel called "auto", which the configuration's own checks judge.
      if (field.empty() && section.rfind("rls", 0) == 0) {
        ++it;
        continue;
      }
      if (field.empty()) return absl::InvalidArgumentError(absl::StrCat(here, ": \"auto\" is only for ", kAccepted));
      autos->push_back({detector, name, field, here});
      it = fields.erase(it);
      continue;
    }
    if (it->second.kind_case() == pbuf::Value::kStructValue && section == "rls" && key == "reference") {
      if (absl::Status s = StripSection(*it->second.mutable_struct_value(), "rls.reference", here, detector, name, autos);
          !s.ok()) {
        return s;
      }
    }
    ++it;
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<StrippedConfig> StripAutoFields(std::string_view json, std::string_view source_name) {
  StrippedConfig out{std::string(json), {}};
  if (json.find("\"auto\"") == std::string_view::npos) return out;  // the common case: the text as given
  pbuf::Value root;
  const auto parsed = pbuf::util::JsonStringToMessage(pbuf::StringPiece(json.data(), json.size()), &root);
  if (!parsed.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(std::string(source_name), ": invalid JSON: ",
                                                   std::string(parsed.message().data(), parsed.message().size())));
  }
  auto fail = [&](const absl::Status& s) {
    return absl::InvalidArgumentError(absl::StrCat(std::string(source_name), ": ", s.message()));
  };
  if (root.kind_case() == pbuf::Value::kStructValue) {
    auto& fields = *root.mutable_struct_value()->mutable_fields();
    auto detectors = fields.find("detectors");
    if (detectors != fields.end() && detectors->second.kind_case() == pbuf::Value::kListValue) {
      auto& list = *detectors->second.mutable_list_value();
      for (int d = 0; d < list.values_size(); ++d) {
        pbuf::Value& detector = *list.mutable_values(d);
        if (detector.kind_case() != pbuf::Value::kStructValue) continue;
        auto& members = *detector.mutable_struct_value()->mutable_fields();
        const auto name_it = members.find("name");
        const std::string name = name_it != members.end() ? name_it->second.string_value() : "";
        for (const char* section : {"delta", "cusum", "rls"}) {
          auto it = members.find(section);
          if (it == members.end() || it->second.kind_case() != pbuf::Value::kStructValue) continue;
          if (absl::Status s = StripSection(*it->second.mutable_struct_value(), section,
                                            absl::StrCat("detectors[", d, "].", section), d, name, &out.autos);
              !s.ok()) {
            return fail(s);
          }
        }
      }
    }
  }
  // Struct members have no order: sort, so that messages and reports do not depend on a hash.
  std::sort(out.autos.begin(), out.autos.end(), [](const AutoField& a, const AutoField& b) {
    return a.detector != b.detector ? a.detector < b.detector : a.path < b.path;
  });
  pbuf::util::JsonPrintOptions print;
  print.add_whitespace = true;
  print.preserve_proto_field_names = true;
  out.json.clear();
  (void)pbuf::util::MessageToJsonString(root, &out.json, print);
  return out;
}

}  // namespace hotfire::formats
