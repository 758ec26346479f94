// CSV labels files: `start_ns,end_ns,kind,name` with kind "fault" or "commanded_transient".
// Errors name the file, line and column. Writing is atomic (temporary file, then rename).
#ifndef HOTFIRE_FORMATS_LABELS_CSV_H_
#define HOTFIRE_FORMATS_LABELS_CSV_H_

#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "hotfire/labels.h"

namespace hotfire::formats {

absl::StatusOr<Labels> ParseLabelsCsv(std::string_view text, std::string_view source_name);
absl::StatusOr<Labels> ReadLabelsCsv(const std::string& path);
absl::Status WriteLabelsCsv(const Labels& labels, const std::string& path);

}  // namespace hotfire::formats

#endif  // HOTFIRE_FORMATS_LABELS_CSV_H_
