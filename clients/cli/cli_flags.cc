#include "cli_flags.h"

#include "absl/flags/flag.h"

ABSL_FLAG(std::string, recording, "", "CSV recording: a time_ns column, then one column per channel");
ABSL_FLAG(std::string, config, "", "JSON run configuration (proto/hotfire/v1/run_config.proto)");
ABSL_FLAG(std::string, labels, "", "CSV labels: start_ns,end_ns,kind,name");
ABSL_FLAG(std::string, bench, "", "replay: RunRecord.bench, e.g. mascotte; sessions list: only that bench's sessions");
ABSL_FLAG(std::string, episodes, "", "CSV of alarm episodes");
ABSL_FLAG(std::string, out_dir, "", "directory for the command's outputs");
ABSL_FLAG(uint64_t, seed, 1, "random seed");
ABSL_FLAG(bool, quiet, false, "do not print progress on stderr");
