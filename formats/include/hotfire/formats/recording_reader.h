// Reading a recording in pieces, whatever its format and size: the interface `hotfire detect`,
// `replay`, `tune`, `evaluate` and `stream` read samples through, so that what they hold is one
// block of samples (and the detectors' bounded windows), not the whole file.
//
// A reader yields consecutive SampleBlocks of the recording's channels, in time order (strictly
// increasing time_ns: readers check it, as ReadRecordingCsv always has). Formats:
//   CSV  (recording_csv.h): header first, then one line per sample; dialects in csv_text.h.
//   HDF5 (recording_hdf5.h): datasets named like the CSV columns (docs/recordings.md).
// OpenRecording picks the format from the file's name (".h5", ".hdf5": HDF5; anything else CSV)
// and maps channels by name for both, so one run configuration reads either.
//
// Errors name the source and where in it ("run.csv:12:3: ..." for CSV, "run.h5:/p_in[1200]: ..."
// for HDF5) and quote at most a short, printable prefix of a bad value (QuoteForError). After an
// error a reader is done: every later Read returns the same error.
//
// A reader is thread-compatible: one thread at a time.
#ifndef HOTFIRE_FORMATS_RECORDING_READER_H_
#define HOTFIRE_FORMATS_RECORDING_READER_H_

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "hotfire/recording.h"

namespace hotfire::formats {

struct RecordingOptions {
  // How a `datetime` time without a UTC offset ("2024-03-09 14:03:00") is read: the IANA zone it
  // is local time of ("Europe/Paris", "UTC"). Empty: such times are read as UTC and the reader
  // warns once (TakeWarnings) that it assumed so. Times with "Z" or "+02:00" need no zone.
  std::string timezone;
  // Longest line or cell a reader accepts, bytes; longer is an error naming the line, so one
  // bad file cannot make a reader hold it whole.
  int64_t max_line_bytes = 1 << 20;
};

// A block of consecutive samples: time_ns and one column per channel, all the same length.
struct SampleBlock {
  std::vector<int64_t> time_ns;
  std::vector<std::vector<double>> columns;

  int64_t size() const { return static_cast<int64_t>(time_ns.size()); }
  // Empties every column but keeps their number and capacity.
  void Clear() {
    time_ns.clear();
    for (std::vector<double>& column : columns) column.clear();
  }
};

class RecordingReader {
 public:
  virtual ~RecordingReader() = default;
  // The channels in column order, known once the reader is open (the CSV header, the HDF5
  // datasets).
  virtual const std::vector<std::string>& channel_names() const = 0;
  // Reads the next samples, at most `max_rows` (>= 1), into `block` (cleared first; its columns
  // resized to the channels). Returns how many were read: 0 at the end of the recording.
  virtual absl::StatusOr<int64_t> Read(int64_t max_rows, SampleBlock* block) = 0;
  // Notes that do not stop the read (a time zone assumed), each once; empties the list.
  virtual std::vector<std::string> TakeWarnings() = 0;
  // The recording's name in messages (its path).
  virtual const std::string& source_name() const = 0;
};

// Opens `path` in the format its name says (see above). NotFoundError naming the path when it
// cannot be opened; InvalidArgumentError for a bad header or layout.
absl::StatusOr<std::unique_ptr<RecordingReader>> OpenRecording(const std::string& path,
                                                               const RecordingOptions& options = {});

// Reads what is left of `reader` into one Recording, refusing (InvalidArgumentError naming the
// source and the limit) a recording of more than `max_samples` samples: for the tools that need
// a whole run at once (tune, evaluate), with a bound a file cannot exceed.
absl::StatusOr<Recording> ReadWholeRecording(RecordingReader& reader, int64_t max_samples);

// `value` for an error message: at most `max_bytes` of it, bytes outside printable ASCII as
// \xHH, and "... (N bytes)" when cut, so a 50 MB cell or a NUL byte cannot swallow the message.
std::string QuoteForError(std::string_view value, size_t max_bytes = 40);

}  // namespace hotfire::formats

#endif  // HOTFIRE_FORMATS_RECORDING_READER_H_
