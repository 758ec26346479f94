// CSV of per-sample detector outputs (hotfire::DetectorOutput), as `hotfire detect` writes them.
//
// Header: `time_ns`, then for every detector d, in order, the 12 columns
//   d.residual,d.delta,d.s1,d.s2,d.<flag_s1 name>,d.<flag_s2 name>,d.state,d.input_fault,
//   d.estimate,d.nis,d.covariance,d.delta_at_floor
// where the flag names are physical ("p_out_below_model"). Rows: time in integer ns, doubles in
// shortest round-trip form ("nan" for NaN), flags as 0/1, state and input_fault by name
// (DetectorStateName / InputFaultName), delta_at_floor as 0/1.
// The CSV dialect is csv_text.h's, separator ','.
//
// OutputsCsvWriter streams rows into a temporary file beside the target and renames it into place
// on Commit, so an interrupted run never leaves a partial file. Movable, not thread-safe.
#ifndef HOTFIRE_FORMATS_OUTPUTS_CSV_H_
#define HOTFIRE_FORMATS_OUTPUTS_CSV_H_

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "hotfire/detector_output.h"
#include "hotfire/formats/text_file.h"

namespace hotfire::formats {

struct OutputColumnsSpec {
  std::vector<std::string> detector_names;
  // Per detector: physical names of flag_s1 / flag_s2, e.g. {"p_out_below_model", "p_out_above_model"}.
  std::vector<std::pair<std::string, std::string>> flag_names;
};

class OutputsCsvWriter {
 public:
  // Checks the spec (as many flag name pairs as detectors; names not empty, free of ',', ';' and
  // line breaks; no two columns alike: InvalidArgumentError), creates the temporary file and
  // writes the header.
  static absl::StatusOr<OutputsCsvWriter> Open(const std::string& path, OutputColumnsSpec spec);

  // One row. `outputs` holds one DetectorOutput per detector, in the spec's order; a row of the
  // wrong width is not written and makes Commit fail with InvalidArgumentError.
  void Append(int64_t time_ns, std::span<const DetectorOutput> outputs);

  // Flushes, checks every write, renames into place. On any error the temporary file is removed.
  absl::Status Commit();

  int64_t rows() const { return rows_; }

  // The header line without its line ending, as Open writes it.
  static std::string HeaderLine(const OutputColumnsSpec& spec);

 private:
  OutputsCsvWriter(AtomicTextFile file, size_t detectors);
  void FlushBuffer();

  AtomicTextFile file_;  // destroyed without Commit: the temporary file is removed
  size_t detectors_ = 0;
  std::string buffer_;
  int64_t rows_ = 0;
  absl::Status error_;
};

// What an outputs file holds, read back (for tests, plots and comparisons).
struct OutputsTable {
  OutputColumnsSpec columns;
  std::vector<int64_t> time_ns;
  std::vector<std::vector<DetectorOutput>> rows;  // rows[i][d]: detector d at time_ns[i]
};

// Errors: InvalidArgumentError "<file>:<line>:<column>: <what>" (1-based line, 1-based FIELD).
absl::StatusOr<OutputsTable> ParseOutputsCsv(std::string_view text, std::string_view source_name);
absl::StatusOr<OutputsTable> ReadOutputsCsv(const std::string& path);

}  // namespace hotfire::formats

#endif  // HOTFIRE_FORMATS_OUTPUTS_CSV_H_
