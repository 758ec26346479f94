// CSV of alarm episodes, one per line: `detector,direction,flag,start_ns,end_ns`, where direction
// is "s1" or "s2" and flag is the flag's physical name (e.g. "p_out_below_model"). Written by
// `hotfire detect`, read by `hotfire evaluate`. Errors name file, line and column; writes are atomic.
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
  std::string detector;
  FlagDirection direction = FlagDirection::kS1;
  std::string flag_name;
  int64_t start_ns = 0;  // first flagged sample
  int64_t end_ns = 0;    // last flagged sample
};

absl::StatusOr<std::vector<AlarmEpisode>> ParseEpisodesCsv(std::string_view text, std::string_view source_name);
absl::StatusOr<std::vector<AlarmEpisode>> ReadEpisodesCsv(const std::string& path);
absl::Status WriteEpisodesCsv(const std::vector<AlarmEpisode>& episodes, const std::string& path);

}  // namespace hotfire::formats

#endif  // HOTFIRE_FORMATS_EPISODES_CSV_H_
