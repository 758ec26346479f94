// hotfire config check FILE...: validates run configurations as `hotfire detect` (and hotfired's
// CreateSession) would load them, without a recording, like `promtool check config`.
//
// Each file is read, parsed through protobuf's JSON mapping with every check of the formats
// library (formats/run_config_json.h: unknown fields, ranges, channels), and its detectors are
// built (RunMonitor::Create, the engine's own checks). Prints "FILE: OK" on stdout for a good
// file and "FILE: <what is wrong and where>" on stderr for a bad one; every file is checked.
// Exit codes: 0 every file good, 1 any file bad, 2 a usage error.
//
// A configuration with "auto" tuning values is a template for `hotfire tune`, not a run
// configuration: it is an error unless --allow_auto, which checks it as tune reads it (the
// "auto" values taken out, everything else as above) and says how many there are.
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "command_line.h"
#include "commands.h"
#include "hotfire/formats/auto_fields.h"
#include "hotfire/formats/run_config_json.h"
#include "hotfire/formats/text_file.h"
#include "hotfire/config_windows.h"
#include "hotfire/run_monitor.h"

namespace hotfire::cli {
namespace {

// "" when `path` is a good configuration, else what is wrong, naming the file and the field.
// `autos` is set to the number of "auto" values taken out (with allow_auto only).
absl::Status CheckOne(const std::string& path, bool allow_auto, size_t* autos) {
  absl::StatusOr<std::string> text = formats::ReadTextFile(path);
  if (!text.ok()) return text.status();
  std::string json = *std::move(text);
  *autos = 0;
  if (allow_auto) {
    absl::StatusOr<formats::StrippedConfig> stripped = formats::StripAutoFields(json, path);
    if (!stripped.ok()) return stripped.status();
    *autos = stripped->autos.size();
    json = std::move(stripped->json);
  }
  absl::StatusOr<RunConfig> config = formats::ParseRunConfigJson(json, path);
  if (!config.ok()) return config.status();
  // As detect refuses it by default, and before Create allocates the windows.
  if (absl::Status s = CheckWindowMemory(*config, kDefaultMaxWindowBytes, "hotfire detect's --max_window_memory_mb");
      !s.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": ", s.message()));
  }
  absl::StatusOr<RunMonitor> monitor = RunMonitor::Create(*config);
  if (!monitor.ok()) return absl::Status(monitor.status().code(), absl::StrCat(path, ": ", monitor.status().message()));
  return absl::OkStatus();
}

}  // namespace

int ConfigCommand(const std::vector<std::string>& args) {
  std::unique_ptr<CLI::App> app = NewCommandApp("hotfire config", "Run configurations (docs/configuration.md).");
  CLI::App* check = AddVerb(*app, "check",
                            "Validates run configurations as detect loads them: parsed, checked and their detectors "
                            "built. Prints FILE: OK per good file; exit 1 if any file is bad.");
  std::vector<std::string> files;
  bool allow_auto = false;
  check->add_option("files", files, "the JSON run configurations to check")->type_name("FILE...");
  check->add_flag("--allow_auto", allow_auto,
                  "accept \"auto\" tuning values (a template for hotfire tune) and check the rest");
  if (std::optional<int> done = ParseCommandLine(*app, args)) return *done;
  if (files.empty()) return UsageError(*check, "no FILE given: hotfire config check FILE...");
  int bad = 0;
  for (const std::string& path : files) {
    size_t autos = 0;
    if (absl::Status s = CheckOne(path, allow_auto, &autos); !s.ok()) {
      // The formats library's messages start with the file's name; others get it here.
      const std::string message(s.message());
      std::fprintf(stderr, "%s\n",
                   message.rfind(path, 0) == 0 ? message.c_str() : absl::StrCat(path, ": ", message).c_str());
      ++bad;
      continue;
    }
    if (autos > 0) {
      std::printf("%s: OK (a template: %zu \"auto\" values for hotfire tune)\n", path.c_str(), autos);
    } else {
      std::printf("%s: OK\n", path.c_str());
    }
  }
  if (bad > 0 && files.size() > 1) std::fprintf(stderr, "%d of %zu files bad\n", bad, files.size());
  return bad > 0 ? 1 : 0;
}

}  // namespace hotfire::cli
