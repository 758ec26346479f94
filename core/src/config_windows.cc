#include "hotfire/config_windows.h"

#include <cstdint>
#include <variant>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "hotfire/detector_kind.h"

namespace hotfire {
namespace {

// samples * per_sample, saturated (a window is validated later; a negative one holds nothing).
int64_t Bytes(int64_t samples, int64_t per_sample) {
  int64_t bytes = 0;
  if (samples <= 0) return 0;
  return __builtin_mul_overflow(samples, per_sample, &bytes) ? INT64_MAX : bytes;
}

void AddReference(const ReferenceConfig& reference, int detector, const std::string& field,
                  std::vector<ConfigWindow>* windows) {
  windows->push_back({detector, field + ".window", reference.reference_samples,
                      Bytes(reference.reference_samples, kWindowBytesPerSample)});
  windows->push_back({detector, field + ".skip", reference.reference_skip_samples, 0});
}

double MiB(int64_t bytes) { return static_cast<double>(bytes) / (1 << 20); }

}  // namespace

std::vector<ConfigWindow> ListWindows(const RunConfig& config) {
  std::vector<ConfigWindow> windows;
  for (size_t i = 0; i < config.detectors.size(); ++i) {
    const DetectorConfig& detector = config.detectors[i];
    const int d = static_cast<int>(i);
    const std::string field = absl::StrCat("detectors[", i, "]");
    if (const auto* signal = std::get_if<SignalResidualConfig>(&detector.kind)) {
      AddReference(signal->reference, d, field + ".signal.reference", &windows);
    } else if (const auto* rls = std::get_if<RlsResidualConfig>(&detector.kind)) {
      AddReference(rls->reference, d, field + ".rls.reference", &windows);
    } else if (const auto* ekf = std::get_if<EkfResidualConfig>(&detector.kind)) {
      AddReference(ekf->reference, d, field + ".ekf.reference", &windows);
    } else if (const auto* model = std::get_if<MultivariateResidualConfig>(&detector.kind)) {
      windows.push_back({d, field + ".multivariate.calibration", model->calibration_samples, 0});
      windows.push_back({d, field + ".multivariate.skip", model->calibration_skip_samples, 0});
    } else if (const auto* group = std::get_if<GroupConfig>(&detector.kind)) {
      windows.push_back({d, field + ".group.coincidence", group->coincidence_samples, 0});
    }
    windows.push_back({d, field + ".hold.max_hold", detector.hold.max_hold_samples, 0});
    if (!UsesCusum(KindOf(detector))) continue;  // no delta
    const DeltaConfig& delta = detector.delta;
    const int64_t per_sample = delta.method == DeltaMethod::kFixed ? 0 : kWindowBytesPerSample;
    windows.push_back({d, field + ".delta.theta", delta.theta_samples, Bytes(delta.theta_samples, per_sample)});
    windows.push_back({d, field + ".delta.guard", delta.guard_samples, Bytes(delta.guard_samples, per_sample)});
    windows.push_back({d, field + ".delta.holdoff", delta.holdoff_samples, 0});
    windows.push_back({d, field + ".delta.calibration", delta.calibration_samples, 0});
  }
  return windows;
}

absl::Status CheckWindowMemory(const RunConfig& config, int64_t max_bytes, std::string_view limit_name) {
  int64_t total = 0;
  const ConfigWindow* largest = nullptr;
  const std::vector<ConfigWindow> windows = ListWindows(config);
  for (const ConfigWindow& window : windows) {
    if (window.bytes <= 0) continue;
    if (__builtin_add_overflow(total, window.bytes, &total)) total = INT64_MAX;
    if (largest == nullptr || window.bytes > largest->bytes) largest = &window;
  }
  if (total <= max_bytes) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrFormat(
      "the detectors' windows would hold about %.1f MiB, over the limit of %.1f MiB (%s); the largest is %s "
      "of detector '%s', %d samples (%.1f MiB at %d bytes a sample): shorten it, or raise the limit",
      MiB(total), MiB(max_bytes), limit_name, largest->field, config.detectors[largest->detector].name,
      largest->samples, MiB(largest->bytes), kWindowBytesPerSample));
}

}  // namespace hotfire
