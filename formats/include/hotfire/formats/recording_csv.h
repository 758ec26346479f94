// CSV recordings: read and write hotfire::Recording.
//
// Format: a header line, then one line per sample. The first column is the time: `time_ns`
// (integer nanoseconds), `time_s` (decimal seconds; up to 9 decimals are converted exactly, other
// forms such as "1e-3" through a double rounded to the nearest ns) or `datetime` (ISO 8601
// "YYYY-MM-DD HH:MM:SS" with optional fraction of up to 9 digits, 'T' allowed for the space and a
// trailing 'Z' accepted; UTC, converted to nanoseconds since the Unix epoch). The other columns
// are channels, named in the header. The separator is ';' when the header contains one, else ','
// (so SKAB's files read as they are). CRLF and LF line endings are both accepted, even mixed;
// empty lines are skipped; empty cells and "nan" are NaN. There is no quoting. See csv_text.h.
//
// Errors are InvalidArgumentError "<file>:<line>:<column>: <what>" with a 1-based line and a
// 1-based FIELD number as the column ("run.csv:12:3: 'x1' is not a number"): a bad header (no
// time column first, an empty or duplicate column name), a cell that is not a number, a ragged
// line, a time that does not increase.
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

// Writes `time_ns,<channels...>` with numbers in shortest round-trip form, so that reading it back
// gives the same doubles bit for bit (NaN as "nan"). Writes to a temporary file beside `path` and
// renames it, so a failure leaves nothing partial. InvalidArgumentError, before anything is
// written, for a recording that would not read back: a channel name that is empty, duplicate or
// holds ',', ';' or a line break; a column whose length is not time_ns's; a time that does not
// increase.
absl::Status WriteRecordingCsv(const Recording& recording, const std::string& path);

}  // namespace hotfire::formats

#endif  // HOTFIRE_FORMATS_RECORDING_CSV_H_
