// Flags shared by several `hotfire` subcommands. Abseil flags are process-global, so a flag that
// two subcommands take is defined once here; a subcommand's own flags live in its file.
#ifndef HOTFIRE_CLIENTS_CLI_CLI_FLAGS_H_
#define HOTFIRE_CLIENTS_CLI_CLI_FLAGS_H_

#include <cstdint>
#include <string>

#include "absl/flags/declare.h"

ABSL_DECLARE_FLAG(std::string, recording);  // CSV recording to read
ABSL_DECLARE_FLAG(std::string, config);     // JSON run configuration
ABSL_DECLARE_FLAG(std::string, labels);     // CSV labels file
ABSL_DECLARE_FLAG(std::string, bench);      // the run record's bench (replay), a filter (sessions list)
ABSL_DECLARE_FLAG(std::string, episodes);   // CSV of alarm episodes (written by detect, read by evaluate)
ABSL_DECLARE_FLAG(std::string, out_dir);    // directory for a command's outputs
ABSL_DECLARE_FLAG(uint64_t, seed);          // random seed
ABSL_DECLARE_FLAG(bool, quiet);             // no progress on stderr

#endif  // HOTFIRE_CLIENTS_CLI_CLI_FLAGS_H_
