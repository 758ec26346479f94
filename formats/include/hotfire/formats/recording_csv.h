// CSV recordings: read and write hotfire::Recording.
//
// Format: a header line, then one line per sample. The first column is the time: `time_ns`
// (integer nanoseconds), `time_s` (decimal seconds) or `datetime` (ISO 8601 "YYYY-MM-DD HH:MM:SS"
// with optional fraction, UTC, converted to nanoseconds since the Unix epoch). The other columns
// are channels, named in the header. The separator is ',' or ';' (detected from the header);
// CRLF and LF line endings are both accepted; empty cells and "nan" are NaN.
//
// Errors name the file, line and column ("run.csv:12:3: 'x1' is not a number"); a bad header,
// a cell that is not a number, a ragged line, a time that does not increase.
//
// Functions are thread-compatible (no shared state).
#ifndef HOTFIRE_FORMATS_RECORDING_CSV_H_
#define HOTFIRE_FORMATS_RECORDING_CSV_H_

#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "hotfire/recording.h"

namespace hotfire::formats {

// Parses CSV text; `source_name` is used in error messages (usually the path).
absl::StatusOr<Recording> ParseRecordingCsv(std::string_view text, std::string_view source_name);
// Reads a file (NotFoundError naming the path when it cannot be opened).
absl::StatusOr<Recording> ReadRecordingCsv(const std::string& path);

// Writes `time_ns,<channels...>` with numbers in shortest round-trip form. Writes to a temporary
// file beside `path` and renames it, so a failure leaves nothing partial.
absl::Status WriteRecordingCsv(const Recording& recording, const std::string& path);

}  // namespace hotfire::formats

#endif  // HOTFIRE_FORMATS_RECORDING_CSV_H_
