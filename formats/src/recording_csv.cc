#include "hotfire/formats/recording_csv.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "hotfire/formats/csv_recording_parser.h"
#include "hotfire/formats/csv_text.h"
#include "hotfire/formats/text_file.h"

namespace hotfire::formats {
namespace {

absl::Status ValidateForWriting(const Recording& recording) {
  if (recording.columns.size() != recording.channel_names.size()) {
    return absl::InvalidArgumentError(absl::StrCat("recording: ", recording.channel_names.size(),
                                                   " channel names but ", recording.columns.size(),
                                                   " columns"));
  }
  std::map<std::string_view, size_t> seen = {{"time_ns", 0}};
  for (size_t c = 0; c < recording.channel_names.size(); ++c) {
    const std::string& name = recording.channel_names[c];
    if (name.empty() || !IsWritableCsvCell(name)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "recording: channel_names[", c, "]: '", name,
          "' cannot be a CSV column name (empty, or holds ',', ';', a line break or edge spaces)"));
    }
    if (!seen.emplace(name, c + 1).second) {
      return absl::InvalidArgumentError(
          absl::StrCat("recording: channel_names[", c, "]: duplicate name '", name, "'"));
    }
    if (recording.columns[c].size() != recording.time_ns.size()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "recording: columns[", c, "] ('", name, "') has ", recording.columns[c].size(),
          " values, time_ns has ", recording.time_ns.size()));
    }
  }
  for (size_t i = 1; i < recording.time_ns.size(); ++i) {
    if (recording.time_ns[i] <= recording.time_ns[i - 1]) {
      return absl::InvalidArgumentError(absl::StrCat("recording: time_ns[", i, "] = ",
                                                     recording.time_ns[i], " is not after time_ns[",
                                                     i - 1, "] = ", recording.time_ns[i - 1]));
    }
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<Recording> ParseRecordingCsv(std::string_view text, std::string_view source_name,
                                            const RecordingOptions& options) {
  absl::StatusOr<CsvRecordingParser> parser = CsvRecordingParser::Create(std::string(source_name), options);
  if (!parser.ok()) return parser.status();
  if (absl::Status s = parser->Feed(text); !s.ok()) return s;
  if (absl::Status s = parser->Finish(); !s.ok()) return s;
  SampleBlock rows;
  parser->TakeRows(&rows);
  Recording recording;
  recording.channel_names = parser->channel_names();
  recording.time_ns = std::move(rows.time_ns);
  recording.columns = std::move(rows.columns);
  return recording;
}

absl::StatusOr<Recording> ReadRecordingCsv(const std::string& path, const RecordingOptions& options) {
  absl::StatusOr<std::unique_ptr<RecordingReader>> reader = OpenCsvRecording(path, options);
  if (!reader.ok()) return reader.status();
  return ReadWholeRecording(**reader, std::numeric_limits<int64_t>::max());
}

absl::Status WriteRecordingCsv(const Recording& recording, const std::string& path) {
  if (absl::Status valid = ValidateForWriting(recording); !valid.ok()) return valid;
  absl::StatusOr<AtomicTextFile> file = AtomicTextFile::Create(path);
  if (!file.ok()) return file.status();
  std::string buffer = "time_ns";
  for (const std::string& name : recording.channel_names) absl::StrAppend(&buffer, ",", name);
  buffer.push_back('\n');
  constexpr size_t kChunk = 1 << 16;
  for (size_t i = 0; i < recording.time_ns.size(); ++i) {
    AppendCsvInt64(recording.time_ns[i], &buffer);
    for (const std::vector<double>& column : recording.columns) {
      buffer.push_back(',');
      AppendCsvDouble(column[i], &buffer);
    }
    buffer.push_back('\n');
    if (buffer.size() >= kChunk) {
      file->Write(buffer);
      buffer.clear();
    }
  }
  file->Write(buffer);
  return file->Commit();
}

}  // namespace hotfire::formats
