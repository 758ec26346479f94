// OpenRecording's choice of format, and what every RecordingReader shares.
#include "hotfire/formats/recording_reader.h"

#include <algorithm>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "hotfire/formats/recording_csv.h"
#include "hotfire/formats/recording_hdf5.h"

namespace hotfire::formats {

absl::StatusOr<std::unique_ptr<RecordingReader>> OpenRecording(const std::string& path,
                                                               const RecordingOptions& options) {
  // ".h5"/".hdf5", also with an object inside the file ("run.h5:/acq/run1").
  if (IsHdf5Path(path)) return OpenHdf5Recording(path, options);
  return OpenCsvRecording(path, options);
}

absl::StatusOr<Recording> ReadWholeRecording(RecordingReader& reader, int64_t max_samples) {
  constexpr int64_t kBlockRows = 1 << 14;
  Recording recording;
  recording.channel_names = reader.channel_names();
  recording.columns.resize(recording.channel_names.size());
  SampleBlock block;
  while (true) {
    absl::StatusOr<int64_t> rows = reader.Read(kBlockRows, &block);
    if (!rows.ok()) return rows.status();
    if (*rows == 0) return recording;
    if (recording.size() + *rows > max_samples) {
      return absl::InvalidArgumentError(absl::StrCat(
          reader.source_name(), ": more than ", max_samples,
          " samples, the most this command holds in memory at once (at line or sample ", recording.size() + *rows,
          "); split the recording, or use `hotfire detect`, which streams it"));
    }
    recording.time_ns.insert(recording.time_ns.end(), block.time_ns.begin(), block.time_ns.end());
    for (size_t c = 0; c < recording.columns.size(); ++c) {
      recording.columns[c].insert(recording.columns[c].end(), block.columns[c].begin(), block.columns[c].end());
    }
  }
}

std::string QuoteForError(std::string_view value, size_t max_bytes) {
  std::string out;
  const size_t shown = std::min(value.size(), max_bytes);
  out.reserve(shown + 24);
  for (size_t i = 0; i < shown; ++i) {
    const auto c = static_cast<unsigned char>(value[i]);
    if (c == '\\') {
      out.append("\\\\");
    } else if (c >= 0x20 && c < 0x7f) {
      out.push_back(static_cast<char>(c));
    } else {
      absl::StrAppendFormat(&out, "\\x%02X", c);
    }
  }
  if (value.size() > max_bytes) absl::StrAppend(&out, "... (", value.size(), " bytes)");
  return out;
}

}  // namespace hotfire::formats
