// libFuzzer target for the run configuration loader, as `hotfire config check` runs it
// (clients/cli/config_command.cc): formats::ParseRunConfigJson, then RunMonitor::Create (the
// engine's own checks, which build every detector). Inputs with "auto" tuning values are also
// checked as `config check --allow_auto` does, through formats::StripAutoFields.
//
// The oracle, besides what the sanitizers catch (and libFuzzer's memory limit, which catches a
// configuration that makes the engine allocate without bound):
//   - errors are INVALID_ARGUMENT and start with the source name;
//   - a configuration that parses is written back (RunConfigToJson, what `config` prints as the
//     effective configuration), that JSON parses again, and writes again to the same text, and
//     RunMonitor::Create gives it the same status as to the original.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "fuzz_require.h"
#include "hotfire/formats/auto_fields.h"
#include "hotfire/formats/run_config_json.h"
#include "hotfire/run_config.h"
#include "hotfire/run_monitor.h"

namespace {

constexpr char kTarget[] = "run_config_fuzzer";
constexpr std::string_view kSource = "run.json";

void Require(bool condition, const char* what, std::string_view detail = {}) {
  hotfire::fuzz::Require(condition, kTarget, what, detail);
}

void RequireNamedError(const absl::Status& status) {
  Require(status.code() == absl::StatusCode::kInvalidArgument, "an error that is not INVALID_ARGUMENT",
          status.ToString());
  Require(std::string(status.message()).starts_with(kSource), "an error without the source name",
          status.ToString());
}

void Check(std::string_view json) {
  absl::StatusOr<hotfire::RunConfig> config = hotfire::formats::ParseRunConfigJson(json, kSource);
  if (!config.ok()) {
    RequireNamedError(config.status());
    return;
  }
  const std::string written = hotfire::formats::RunConfigToJson(*config);
  absl::StatusOr<hotfire::RunConfig> again = hotfire::formats::ParseRunConfigJson(written, kSource);
  Require(again.ok(), "a configuration that parsed does not parse once written back",
          again.status().ToString() + "\n" + written);
  Require(hotfire::formats::RunConfigToJson(*again) == written, "a written-back configuration writes another text",
          written);
  const absl::StatusOr<hotfire::RunMonitor> monitor = hotfire::RunMonitor::Create(*std::move(config));
  const absl::StatusOr<hotfire::RunMonitor> monitor_again = hotfire::RunMonitor::Create(*std::move(again));
  Require(monitor.status() == monitor_again.status(),
          "RunMonitor::Create judges a written-back configuration otherwise",
          monitor.status().ToString() + "\n" + monitor_again.status().ToString() + "\n" + written);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view json(reinterpret_cast<const char*>(data), size);
  Check(json);
  if (json.find("auto") == std::string_view::npos) return 0;
  const absl::StatusOr<hotfire::formats::StrippedConfig> stripped = hotfire::formats::StripAutoFields(json, kSource);
  if (!stripped.ok()) {
    RequireNamedError(stripped.status());
    return 0;
  }
  if (!stripped->autos.empty()) Check(stripped->json);
  return 0;
}
