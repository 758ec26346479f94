// CSV of alarm episodes: the header `detector,direction,flag,start_ns,end_ns`, then one episode
// per line, where direction is "s1" or "s2" and flag is the flag's physical name (e.g.
// "p_out_below_model"); [start_ns, end_ns] are the times of the first and last flagged samples,
// end_ns >= start_ns. Written by `hotfire detect`, read by `hotfire evaluate`. The CSV dialect
// (CRLF/LF, empty lines, no quoting) is csv_text.h's, with ',' as the only separator.
//
// AlarmEpisode lives here rather than in core because it is the file's record: the core reports
// AlarmEvents (indices, raise/clear), the evaluation defines its own input types, and this is the
// named, closed interval the two exchange through the file.
//
// Errors are InvalidArgumentError "<file>:<line>:<column>: <what>" (1-based line, 1-based FIELD
// number). Writes are atomic and refuse episodes that would not read back. Thread-compatible.
#ifndef HOTFIRE_FORMATS_EPISODES_CSV_H_
#define HOTFIRE_FORMATS_EPISODES_CSV_H_

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "hotfire/detector_output.h"

namespace hotfire::formats {

struct AlarmEpisode {
  std::string detector;   // DetectorConfig::name, not empty
  FlagDirection direction = FlagDirection::kS1;
  std::string flag_name;  // physical name of the flag, e.g. "p_out_below_model", not empty
  int64_t start_ns = 0;   // first flagged sample
  int64_t end_ns = 0;     // last flagged sample

  friend bool operator==(const AlarmEpisode&, const AlarmEpisode&) = default;
};

absl::StatusOr<std::vector<AlarmEpisode>> ParseEpisodesCsv(std::string_view text, std::string_view source_name);
absl::StatusOr<std::vector<AlarmEpisode>> ReadEpisodesCsv(const std::string& path);
absl::Status WriteEpisodesCsv(const std::vector<AlarmEpisode>& episodes, const std::string& path);

}  // namespace hotfire::formats

#endif  // HOTFIRE_FORMATS_EPISODES_CSV_H_
