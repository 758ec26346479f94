// CSV recordings: read and write hotfire::Recording.
//
// Format: a header line, then one line per sample. The first column is the time: `time_ns`
// (integer nanoseconds), `time_s` (decimal seconds) or `datetime` (ISO 8601 with an optional UTC
// offset; without one, local time of RecordingOptions::timezone, or UTC with a warning): every
// form is in recording_time.h. The other columns are channels, named in the header. The separator
// is ';' when the header holds one outside quotes, else ',' (so SKAB's files read as they are).
// Cells may be quoted as RFC 4180 says ("a,b", "" for a quote inside, a quoted header name); in
// a ';' file a number may have a decimal comma ("1,5") or point ("1.5"). CRLF and LF line
// endings are both accepted, even mixed; empty lines are skipped; empty cells and "nan" are NaN.
// The dialect is in csv_text.h; the parser, which reads any of this in pieces, in
// csv_recording_parser.h.
//
// Errors are InvalidArgumentError "<file>:<line>:<column>: <what>" with a 1-based line and a
// 1-based FIELD number as the column ("run.csv:12:3: 'x1' is not a number"): a bad header (no
// time column first, an empty or duplicate column name), a cell that is not a number, a ragged
// line, a time that does not increase, a line longer than RecordingOptions::max_line_bytes, a
// recording with a header and no sample ("<file>: no samples: ..."). A bad cell is quoted by at
// most its first 40 bytes, unprintable bytes as \xHH (QuoteForError).
//
// Functions are thread-compatible (no shared state).
#ifndef HOTFIRE_FORMATS_RECORDING_CSV_H_
#define HOTFIRE_FORMATS_RECORDING_CSV_H_

#include <memory>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "hotfire/formats/recording_reader.h"
#include "hotfire/recording.h"

namespace hotfire::formats {

// Parses CSV text; `source_name` is used in error messages (usually the path). Warnings (a time
// zone assumed) are dropped: a caller that shows them reads through OpenCsvRecording.
absl::StatusOr<Recording> ParseRecordingCsv(std::string_view text, std::string_view source_name,
                                            const RecordingOptions& options = {});
// Reads a whole file, in chunks (NotFoundError naming the path when it cannot be opened).
absl::StatusOr<Recording> ReadRecordingCsv(const std::string& path, const RecordingOptions& options = {});

// The CSV RecordingReader (recording_reader.h) of `path`: reads it in 64 KiB chunks through a
// CsvRecordingParser, and the header at once, so channel_names() is known on return.
absl::StatusOr<std::unique_ptr<RecordingReader>> OpenCsvRecording(const std::string& path,
                                                                  const RecordingOptions& options = {});

// Writes `time_ns,<channels...>` with numbers in shortest round-trip form, so that reading it back
// gives the same doubles bit for bit (NaN as "nan"). Writes to a temporary file beside `path` and
// renames it, so a failure leaves nothing partial. InvalidArgumentError, before anything is
// written, for a recording that would not read back: a channel name that is empty, duplicate or
// holds ',', ';' or a line break; a column whose length is not time_ns's; a time that does not
// increase.
absl::Status WriteRecordingCsv(const Recording& recording, const std::string& path);

}  // namespace hotfire::formats

#endif  // HOTFIRE_FORMATS_RECORDING_CSV_H_
