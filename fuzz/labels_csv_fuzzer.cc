// libFuzzer target for formats::ParseLabelsCsv (labels_csv.h): any bytes as a labels file.
//
// The oracle, besides what the sanitizers catch:
//   - an error is INVALID_ARGUMENT and starts with the source name;
//   - every interval read has a known kind and end_ns >= start_ns (the format's promise);
//   - labels that read are written back (FormatLabelsCsv, the text WriteLabelsCsv writes), and
//     that text reads again to the same labels, and writes again to the same text.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "fuzz_require.h"
#include "hotfire/formats/labels_csv.h"
#include "hotfire/labels.h"

namespace {

constexpr char kTarget[] = "labels_csv_fuzzer";
constexpr std::string_view kSource = "labels.csv";

void Require(bool condition, const char* what, std::string_view detail = {}) {
  hotfire::fuzz::Require(condition, kTarget, what, detail);
}

bool Same(const hotfire::Labels& a, const hotfire::Labels& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].start_ns != b[i].start_ns || a[i].end_ns != b[i].end_ns || a[i].kind != b[i].kind ||
        a[i].name != b[i].name) {
      return false;
    }
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const absl::StatusOr<hotfire::Labels> labels = hotfire::formats::ParseLabelsCsv(text, kSource);
  if (!labels.ok()) {
    Require(labels.status().code() == absl::StatusCode::kInvalidArgument, "an error that is not INVALID_ARGUMENT",
            labels.status().ToString());
    Require(std::string(labels.status().message()).starts_with(kSource), "an error without the source name",
            labels.status().ToString());
    return 0;
  }
  for (const hotfire::LabelInterval& label : *labels) {
    Require(label.end_ns >= label.start_ns, "an interval read with end_ns before start_ns");
    Require(label.kind == hotfire::LabelKind::kFault || label.kind == hotfire::LabelKind::kCommandedTransient ||
                label.kind == hotfire::LabelKind::kNuisance,
            "an interval read with an unknown kind");
  }
  const absl::StatusOr<std::string> written = hotfire::formats::FormatLabelsCsv(*labels);
  Require(written.ok(), "labels that read do not write back", written.status().ToString());
  const absl::StatusOr<hotfire::Labels> again = hotfire::formats::ParseLabelsCsv(*written, kSource);
  Require(again.ok(), "written labels do not read back", again.status().ToString() + "\n" + *written);
  Require(Same(*again, *labels), "written labels read back different", *written);
  const absl::StatusOr<std::string> rewritten = hotfire::formats::FormatLabelsCsv(*again);
  Require(rewritten.ok() && *rewritten == *written, "labels read back write another text", *written);
  return 0;
}
