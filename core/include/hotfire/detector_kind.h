// The kinds of detector, by name: the one place that maps a DetectorConfig to its kind, the
// kind to its name (in outputs, metrics labels, the service's DetectorInfo, the dashboard) and
// says what its flag is evidence of.
//
// Plain functions of their arguments: thread-safe.
#ifndef HOTFIRE_DETECTOR_KIND_H_
#define HOTFIRE_DETECTOR_KIND_H_

#include <cstdint>
#include <string_view>
#include <variant>

#include "hotfire/run_config.h"

namespace hotfire {

enum class DetectorKind : uint8_t {
  kSignal = 0,        // a channel minus its reference (signal_residual.h)
  kPassthrough = 1,   // a residual the client computed
  kRls = 2,           // c_hat of Eq. (5) minus its reference (rls_residual.h)
  kEkf = 3,           // the Kalman filter of Eq. (6) (ekf_residual.h)
  kRedline = 4,       // fixed limits on a channel (redline.h): a decision rule, no CUSUM
  kMultivariate = 5,  // a learned linear model of several channels (multivariate_residual.h)
  kGroup = 6,         // k-of-n over earlier detectors' flags (group_vote.h): a decision rule
};
inline constexpr int kDetectorKindCount = 7;

// DetectorConfig::kind holds the configuration of kind k at variant index k.
static_assert(std::variant_size_v<decltype(DetectorConfig::kind)> == kDetectorKindCount);
static_assert(std::is_same_v<std::variant_alternative_t<static_cast<size_t>(DetectorKind::kRedline),
                                                        decltype(DetectorConfig::kind)>,
                             RedlineConfig>);
static_assert(std::is_same_v<std::variant_alternative_t<static_cast<size_t>(DetectorKind::kGroup),
                                                        decltype(DetectorConfig::kind)>,
                             GroupConfig>);

inline DetectorKind KindOf(const DetectorConfig& config) { return static_cast<DetectorKind>(config.kind.index()); }

// "signal", "passthrough", "rls", "ekf", "redline", "multivariate", "group".
std::string_view DetectorKindName(DetectorKind kind);
inline std::string_view DetectorKindName(const DetectorConfig& config) { return DetectorKindName(KindOf(config)); }

// Whether the kind's flags come from a residual, delta and the CUSUM of Eq. (7) (every kind but
// the redline and the group, which decide by their own rule).
inline bool UsesCusum(DetectorKind kind) { return kind != DetectorKind::kRedline && kind != DetectorKind::kGroup; }

// What a raised flag tells the people reading it.
enum class FlagEvidence : uint8_t {
  // The flag stays up for as long as the fault does: a redline, a CUSUM detector whose
  // references and delta hold while it flags (FaultHoldConfig), a group of such detectors.
  kFaultState = 0,
  // The flag marks changes: its references and delta learn what it flags, so a persistent
  // fault is flagged at its edges and then fades. Its silence is not "no fault".
  kChange = 1,
};

std::string_view FlagEvidenceName(FlagEvidence evidence);  // "fault_state", "change"

// The evidence of detectors[index] of `config` (a group's is kFaultState only if every member's
// is; unknown members count as kChange). `index` must be in range.
FlagEvidence EvidenceOf(const RunConfig& config, int index);

}  // namespace hotfire

#endif  // HOTFIRE_DETECTOR_KIND_H_
