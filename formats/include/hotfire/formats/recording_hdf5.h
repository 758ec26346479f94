// HDF5 recordings: a RecordingReader over an HDF5 file, in one of the two layouts data
// acquisition systems export (docs/recordings.md, "## HDF5"), with the channels named as the
// columns of a CSV recording, so one run configuration reads either.
//
// Where in the file: `run.h5` reads the root group; `run.h5:/acq/run1` reads the group or dataset
// /acq/run1 (the part after the first ".h5:" or ".hdf5:", any case, whose next character is '/').
// What the object is decides the layout:
//   (a) a group: one 1-D dataset per channel and a time dataset `time_ns` (any integer type,
//       nanoseconds) or `time_s` (float32/float64 seconds, rounded to the nearest ns), all of the
//       same length. Channels are the group's other datasets, in creation order when the group
//       tracks it (h5py's track_order=True, scripts/csv_to_hdf5.py) and by name otherwise;
//       subgroups are skipped.
//   (b) a 1-D dataset of a compound type (a "table", as h5py and PyTables write it): one field
//       `time_ns` or `time_s` as above, every other field a channel, in field order.
// Channel values of any integer or floating-point type are converted to double; a `units`
// attribute, if any, is not read (the run configuration says each channel's unit).
//
// Memory is bounded by the block, not the file: each Read reads at most max_rows rows of every
// dataset through a hyperslab, never a whole dataset. Time must increase strictly, across blocks
// too. What a file controls is bounded: at most kMaxHdf5Channels channels (and kMaxHdf5Members
// members of the group), names of at most kMaxHdf5NameBytes bytes without control characters,
// chunks and chunk caches as below.
//
// Errors are InvalidArgumentError "<file>:<object>[<row>]: <what>", e.g.
// "run.h5:/acq/p_in: has 1199 rows, /acq/time_ns has 1200" or
// "run.h5:/acq/time_ns[1200]: time 5000 ns is not after the previous sample's (5000 ns, row 1199)";
// NotFoundError when the file or the object does not exist (naming what the group holds). HDF5's
// own error stack is never printed: its innermost message becomes part of the Status.
//
// A reader is thread-compatible (one thread at a time). Readers in different threads are safe:
// Debian's libhdf5 is built thread-safe, which serializes its calls behind one lock.
#ifndef HOTFIRE_FORMATS_RECORDING_HDF5_H_
#define HOTFIRE_FORMATS_RECORDING_HDF5_H_

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "hotfire/formats/recording_reader.h"

namespace hotfire::formats {

inline constexpr int kMaxHdf5Channels = 1024;
inline constexpr int kMaxHdf5Members = 4096;  // links in the group, datasets or not
inline constexpr int kMaxHdf5NameBytes = 255;
// A chunked dataset's chunk cache holds a whole chunk, so a Read of fewer rows than a chunk
// does not decompress it again: chunks of at most 64 MiB, caches of at most 1 GiB in all.
inline constexpr int64_t kMaxHdf5ChunkBytes = int64_t{64} << 20;
inline constexpr int64_t kMaxHdf5ChunkCacheBytes = int64_t{1} << 30;

// `path` split into the file and the object inside it ("/" when the path names no object).
struct Hdf5Location {
  std::string file;
  std::string object;
};
// Splits "run.h5:/acq/run1" (see above). A path with no ".h5:/" or ".hdf5:/" is all file.
Hdf5Location SplitHdf5Path(std::string_view path);
// Whether OpenRecording should read `path` as HDF5: its file part ends in ".h5" or ".hdf5"
// (ASCII case ignored).
bool IsHdf5Path(std::string_view path);

// Opens the recording at `path` (a file, optionally ":/object"). `options` is accepted for
// symmetry with the CSV reader; none of its fields applies to HDF5 (times are numbers, not text).
absl::StatusOr<std::unique_ptr<RecordingReader>> OpenHdf5Recording(const std::string& path,
                                                                   const RecordingOptions& options = {});

}  // namespace hotfire::formats

#endif  // HOTFIRE_FORMATS_RECORDING_HDF5_H_
