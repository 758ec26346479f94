// CSV labels files: the header `start_ns,end_ns,kind,name`, then one interval per line, with kind
// "fault", "commanded_transient" or "nuisance" (LabelKindName: a nuisance is not a fault, e.g. a
// sensor-noise burst; evaluation counts alarms there as false alarms, apart) and [start_ns, end_ns]
// inclusive, end_ns >= start_ns. `name` may be empty and is one line of text: it may hold ';' and
// inner spaces, not a control character (a byte below 0x20 but a tab, or 0x7f: a stray carriage return is
// an error naming the line, not part of a name). Lines are not required to be in time order. The
// CSV dialect (CRLF/LF, empty lines, no quoting, cells trimmed of spaces and tabs) is
// csv_text.h's, with ',' as the only separator.
//
// Errors are InvalidArgumentError "<file>:<line>:<column>: <what>" with a 1-based line and a
// 1-based FIELD number as the column. Writing is atomic (temporary file, then rename) and
// refuses, with InvalidArgumentError, labels that would not read back (end before start, a name
// holding ',', a control character or edge spaces): whatever ParseLabelsCsv reads, it writes back
// to a text that reads the same (fuzz/labels_csv_fuzzer.cc checks it). Thread-compatible.
#ifndef HOTFIRE_FORMATS_LABELS_CSV_H_
#define HOTFIRE_FORMATS_LABELS_CSV_H_

#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "hotfire/labels.h"

namespace hotfire::formats {

absl::StatusOr<Labels> ParseLabelsCsv(std::string_view text, std::string_view source_name);
absl::StatusOr<Labels> ReadLabelsCsv(const std::string& path);  // NotFoundError naming the path
// The text WriteLabelsCsv writes (header and one line per interval, LF line endings), refusing
// what would not read back as WriteLabelsCsv does.
absl::StatusOr<std::string> FormatLabelsCsv(const Labels& labels);
absl::Status WriteLabelsCsv(const Labels& labels, const std::string& path);

}  // namespace hotfire::formats

#endif  // HOTFIRE_FORMATS_LABELS_CSV_H_
