// A recording: time-stamped samples of named channels, column by column.
//
// time_ns is strictly increasing (readers check it); columns[c][i] is channel c at time_ns[i], in
// the channel's own unit (the run configuration says which). Plain value type.
#ifndef HOTFIRE_RECORDING_H_
#define HOTFIRE_RECORDING_H_

#include <cstdint>
#include <string>
#include <vector>

namespace hotfire {

struct Recording {
  std::vector<std::string> channel_names;
  std::vector<int64_t> time_ns;
  std::vector<std::vector<double>> columns;  // one per channel, each time_ns.size() long

  int64_t size() const { return static_cast<int64_t>(time_ns.size()); }
  // Index of a channel by name, or -1.
  int ChannelIndex(const std::string& name) const {
    for (size_t c = 0; c < channel_names.size(); ++c) {
      if (channel_names[c] == name) return static_cast<int>(c);
    }
    return -1;
  }
};

}  // namespace hotfire

#endif  // HOTFIRE_RECORDING_H_
