// A push parser for CSV recordings: bytes in, in pieces split anywhere (mid-line, mid-UTF-8,
// mid-quote), rows of samples out. It is what every CSV recording is read through: a file in
// 64 KiB chunks (OpenRecording), a whole text (ParseRecordingCsv), standard input as it arrives
// (`hotfire stream`). Whatever the split, the rows, warnings and errors are the same as for the
// whole text fed at once.
//
// Format (recording_csv.h has the whole of it; the dialect is in csv_text.h): a header line
// whose first column names the time (time_ns, time_s or datetime: recording_time.h) and whose
// other columns name the channels; then one line per sample. The separator is ';' when the
// header holds one outside quotes, else ','. RFC 4180 quoting; in a ';' file a decimal comma.
// Empty cells and "nan" are NaN. Times must increase strictly.
//
// Memory: the parser holds the rows parsed and not yet taken (TakeRows), and at most one partial
// line of at most options.max_line_bytes; a longer line is an error as soon as it is seen, so
// a file without line breaks cannot make it buffer more.
//
// Errors are InvalidArgumentError "<source>:<line>:<column>: <what>" (1-based physical line;
// column = 1-based field), with at most a short printable prefix of a bad cell (QuoteForError).
// After an error the parser is done: Feed and Finish return that error again, and the rows
// parsed before it (lines before the bad one) can still be taken.
//
// Movable value type; not thread-safe: one thread at a time.
#ifndef HOTFIRE_FORMATS_CSV_RECORDING_PARSER_H_
#define HOTFIRE_FORMATS_CSV_RECORDING_PARSER_H_

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "hotfire/formats/csv_text.h"
#include "hotfire/formats/recording_reader.h"
#include "hotfire/formats/recording_time.h"

namespace hotfire::formats {

class CsvRecordingParser {
 public:
  // `source_name` names the input in messages (a path, "<stdin>"). InvalidArgumentError for a
  // bad option: an unknown options.timezone, max_line_bytes < 1.
  static absl::StatusOr<CsvRecordingParser> Create(std::string source_name, RecordingOptions options = {});

  // The next piece of the input, any length (empty is fine). Parses every complete line in it;
  // keeps the rest for the next Feed. The first error stops the parser (see above).
  absl::Status Feed(std::string_view bytes);
  // The end of the input: parses the last line, even without a line ending. Errors: an empty
  // input ("empty file: expected a header line"), a header without any sample ("no samples"),
  // a quoted cell still open. Feed must not be called afterwards (FailedPreconditionError).
  absl::Status Finish();

  bool header_read() const { return header_read_; }
  // The channels in column order (the header without its time column); empty until header_read.
  const std::vector<std::string>& channel_names() const { return channel_names_; }
  // The header's first column ("time_ns", "time_s", "datetime"); empty until header_read.
  const std::string& time_column() const { return time_column_; }
  // ';' or ','; meaningful once header_read.
  char separator() const { return separator_; }

  // Moves the rows parsed so far into `block` (whose previous content is dropped; its columns
  // resized to the channels) and returns their number.
  int64_t TakeRows(SampleBlock* block);
  // The same for at most `max_rows` (>= 1) of them, the oldest first; the rest stay pending.
  int64_t TakeRows(SampleBlock* block, int64_t max_rows);
  int64_t pending_rows() const { return pending_.size(); }
  // Every row parsed since Create, taken or not.
  int64_t rows_parsed() const { return rows_parsed_; }
  // The 1-based line of the last row parsed (0 before the first).
  int64_t last_row_line() const { return last_row_line_; }

  // Notes that do not stop the parse, each once: today only that times without a UTC offset
  // were read as UTC because no time zone was given. Empties the list.
  std::vector<std::string> TakeWarnings();

  const std::string& source_name() const { return source_name_; }

 private:
  CsvRecordingParser(std::string source_name, RecordingOptions options);

  // One record (without its line ending) that starts on line `line`. Sets error_ on failure.
  absl::Status ParseRecord(std::string_view record, int64_t line);
  absl::Status ParseHeader(std::string_view record, int64_t line);
  absl::Status ParseRow(std::string_view record, int64_t line);
  // A complete record found in the input: strips '\r', skips it when empty, counts its lines.
  absl::Status TakeRecord(std::string_view record);
  absl::Status Fail(absl::Status status);
  absl::Status LineTooLong(int64_t line) const;

  std::string source_name_;
  RecordingOptions options_;
  absl::Status error_;  // the first error; sticky
  bool finished_ = false;

  // The line being assembled across Feeds (without what was already scanned being rescanned).
  CsvRecordScanner scanner_;
  std::string partial_;
  bool at_start_ = true;   // nothing but possibly part of a byte-order mark seen yet
  int64_t next_line_ = 1;  // the physical line the next record starts on

  bool header_read_ = false;
  int64_t header_line_ = 0;
  char separator_ = ',';
  std::string time_column_;
  std::vector<std::string> channel_names_;
  std::optional<RecordingTimeParser> time_parser_;
  bool warned_utc_ = false;
  std::vector<std::string> warnings_;

  std::vector<std::string_view> fields_;  // scratch, reused per line
  std::string unescaped_;                 // scratch for quoted cells
  SampleBlock pending_;
  int64_t rows_parsed_ = 0;
  std::optional<int64_t> last_time_ns_;
  int64_t last_row_line_ = 0;
};

}  // namespace hotfire::formats

#endif  // HOTFIRE_FORMATS_CSV_RECORDING_PARSER_H_
