#include "hotfire/metrics/process_collector.h"

#include <sys/resource.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <utility>

#include "absl/strings/numbers.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"

namespace hotfire::metrics {
namespace {

std::string ReadAll(const char* path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::optional<double> Number(absl::string_view text) {
  double value = 0;
  if (!absl::SimpleAtod(text, &value)) return std::nullopt;
  return value;
}

void Add(std::vector<prometheus::MetricFamily>* families, std::string name, std::string help,
         prometheus::MetricType type, const std::optional<double>& value) {
  if (!value.has_value()) return;
  prometheus::ClientMetric metric;
  if (type == prometheus::MetricType::Counter) {
    metric.counter.value = *value;
  } else {
    metric.gauge.value = *value;
  }
  families->push_back({std::move(name), std::move(help), type, {metric}});
}

}  // namespace

ProcessFigures ParseProcFiles(const std::string& stat, const std::string& statm, const std::string& proc_stat,
                              double ticks_per_second, double page_bytes) {
  ProcessFigures figures;
  // Fields after "pid (comm) ": state is field 3, so field k is after[k - 3].
  const size_t close = stat.rfind(')');
  if (close != std::string::npos && close + 2 <= stat.size()) {
    const std::vector<absl::string_view> after =
        absl::StrSplit(absl::string_view(stat).substr(close + 2), ' ', absl::SkipEmpty());
    if (after.size() > 22 - 3) {
      const std::optional<double> utime = Number(after[14 - 3]), stime = Number(after[15 - 3]);
      if (utime && stime && ticks_per_second > 0) figures.cpu_seconds = (*utime + *stime) / ticks_per_second;
      const std::optional<double> start = Number(after[22 - 3]);
      for (absl::string_view line : absl::StrSplit(proc_stat, '\n')) {
        if (!absl::ConsumePrefix(&line, "btime ")) continue;
        const std::optional<double> boot = Number(line);
        if (boot && start && ticks_per_second > 0) figures.start_time_seconds = *boot + *start / ticks_per_second;
      }
    }
  }
  const std::vector<absl::string_view> pages = absl::StrSplit(statm, ' ', absl::SkipEmpty());
  if (pages.size() >= 2) {
    if (const std::optional<double> size = Number(pages[0])) figures.virtual_bytes = *size * page_bytes;
    if (const std::optional<double> resident = Number(pages[1])) figures.resident_bytes = *resident * page_bytes;
  }
  return figures;
}

ProcessFigures ReadProcessFigures() {
  ProcessFigures figures =
      ParseProcFiles(ReadAll("/proc/self/stat"), ReadAll("/proc/self/statm"), ReadAll("/proc/stat"),
                     static_cast<double>(::sysconf(_SC_CLK_TCK)), static_cast<double>(::sysconf(_SC_PAGESIZE)));
  std::error_code error;
  double fds = 0;
  for (std::filesystem::directory_iterator it("/proc/self/fd", error), end; !error && it != end; it.increment(error)) {
    ++fds;
  }
  // The iterator's own descriptor was open while counting.
  if (!error) figures.open_fds = fds > 0 ? fds - 1 : 0;
  rlimit limit{};
  if (::getrlimit(RLIMIT_NOFILE, &limit) == 0 && limit.rlim_cur != RLIM_INFINITY) {
    figures.max_fds = static_cast<double>(limit.rlim_cur);
  }
  return figures;
}

std::vector<prometheus::MetricFamily> ProcessCollector::Collect() const {
  const ProcessFigures f = ReadProcessFigures();
  std::vector<prometheus::MetricFamily> families;
  using prometheus::MetricType;
  Add(&families, "process_cpu_seconds_total", "User and system CPU time spent, s", MetricType::Counter, f.cpu_seconds);
  Add(&families, "process_resident_memory_bytes", "Resident memory size, bytes", MetricType::Gauge, f.resident_bytes);
  Add(&families, "process_virtual_memory_bytes", "Virtual memory size, bytes", MetricType::Gauge, f.virtual_bytes);
  Add(&families, "process_open_fds", "Open file descriptors", MetricType::Gauge, f.open_fds);
  Add(&families, "process_max_fds", "Maximum open file descriptors (RLIMIT_NOFILE)", MetricType::Gauge, f.max_fds);
  Add(&families, "process_start_time_seconds", "Start time of the process since the Unix epoch, s",
      MetricType::Gauge, f.start_time_seconds);
  return families;
}

}  // namespace hotfire::metrics
