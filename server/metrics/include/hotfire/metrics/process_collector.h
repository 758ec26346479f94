// ProcessCollector: the standard process_* series (the names every Prometheus client library
// uses, so existing dashboards and rules work), read from /proc when Prometheus scrapes.
// prometheus-cpp 1.0 has no process collector.
//
//   process_cpu_seconds_total        user + system CPU time, s       (/proc/self/stat utime, stime)
//   process_resident_memory_bytes    resident set size, bytes         (/proc/self/statm resident)
//   process_virtual_memory_bytes     virtual memory size, bytes       (/proc/self/statm size)
//   process_open_fds                 open file descriptors            (entries of /proc/self/fd)
//   process_max_fds                  the RLIMIT_NOFILE soft limit
//   process_start_time_seconds       start, Unix time, s              (stat starttime + /proc/stat btime)
//
// A file that cannot be read leaves its series out. Linux only. Thread-safe (no state).
#ifndef HOTFIRE_METRICS_PROCESS_COLLECTOR_H_
#define HOTFIRE_METRICS_PROCESS_COLLECTOR_H_

#include <optional>
#include <string>
#include <vector>

#include "prometheus/collectable.h"
#include "prometheus/metric_family.h"

namespace hotfire::metrics {

struct ProcessFigures {
  std::optional<double> cpu_seconds;
  std::optional<double> resident_bytes;
  std::optional<double> virtual_bytes;
  std::optional<double> open_fds;
  std::optional<double> max_fds;
  std::optional<double> start_time_seconds;
};

// Parses the contents of /proc/<pid>/stat (the comm field may hold spaces and parentheses),
// statm and /proc/stat as given; `ticks_per_second` and `page_bytes` from sysconf. Exposed for tests.
ProcessFigures ParseProcFiles(const std::string& stat, const std::string& statm, const std::string& proc_stat,
                              double ticks_per_second, double page_bytes);

// The figures of this process now.
ProcessFigures ReadProcessFigures();

class ProcessCollector final : public prometheus::Collectable {
 public:
  std::vector<prometheus::MetricFamily> Collect() const override;
};

}  // namespace hotfire::metrics

#endif  // HOTFIRE_METRICS_PROCESS_COLLECTOR_H_
