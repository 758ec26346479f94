#include "hotfire/detector_kind.h"

#include <string>

namespace hotfire {

std::string_view DetectorKindName(DetectorKind kind) {
  switch (kind) {
    case DetectorKind::kSignal: return "signal";
    case DetectorKind::kPassthrough: return "passthrough";
    case DetectorKind::kRls: return "rls";
    case DetectorKind::kEkf: return "ekf";
    case DetectorKind::kRedline: return "redline";
    case DetectorKind::kMultivariate: return "multivariate";
    case DetectorKind::kGroup: return "group";
  }
  return "unknown";
}

std::string_view FlagEvidenceName(FlagEvidence evidence) {
  switch (evidence) {
    case FlagEvidence::kFaultState: return "fault_state";
    case FlagEvidence::kChange: return "change";
  }
  return "unknown";
}

namespace {

bool DeltaFrozen(const DeltaConfig& delta) {
  return delta.method == DeltaMethod::kFixed || delta.calibration_samples > 0;
}

bool ReferenceFrozen(const ReferenceConfig& reference) { return reference.kind == ReferenceKind::kCalibrationMean; }

// Whether a CUSUM detector without a hold keeps a persistent fault flagged: nothing it measures
// against (reference, model, delta) learns after its calibration.
bool FrozenWithoutHold(const DetectorConfig& detector) {
  if (!DeltaFrozen(detector.delta)) return false;
  switch (KindOf(detector)) {
    case DetectorKind::kSignal: return ReferenceFrozen(std::get<SignalResidualConfig>(detector.kind).reference);
    case DetectorKind::kPassthrough: return true;
    case DetectorKind::kRls: return ReferenceFrozen(std::get<RlsResidualConfig>(detector.kind).reference);
    case DetectorKind::kEkf: {
      // The filter absorbs a fault into d whatever its reference: only d's deviation from a frozen
      // reference keeps it.
      const auto& ekf = std::get<EkfResidualConfig>(detector.kind);
      return ekf.residual == EkfResidualKind::kParameterDeviation && ReferenceFrozen(ekf.reference);
    }
    case DetectorKind::kMultivariate:
      return std::get<MultivariateResidualConfig>(detector.kind).update_forgetting_factor >= 1.0;
    default: return false;
  }
}

// Depth-bounded: members are defined before their group, so the recursion only goes backwards.
FlagEvidence EvidenceAt(const RunConfig& config, int index) {
  const DetectorConfig& detector = config.detectors[static_cast<size_t>(index)];
  switch (KindOf(detector)) {
    case DetectorKind::kRedline: return FlagEvidence::kFaultState;
    case DetectorKind::kGroup: {
      const auto& group = std::get<GroupConfig>(detector.kind);
      if (group.members.empty()) return FlagEvidence::kChange;
      for (const std::string& member : group.members) {
        int found = -1;
        for (int j = 0; j < index; ++j) {
          if (config.detectors[static_cast<size_t>(j)].name == member) found = j;
        }
        if (found < 0 || EvidenceAt(config, found) != FlagEvidence::kFaultState) return FlagEvidence::kChange;
      }
      return FlagEvidence::kFaultState;
    }
    default:
      return detector.hold.enabled || FrozenWithoutHold(detector) ? FlagEvidence::kFaultState : FlagEvidence::kChange;
  }
}

}  // namespace

FlagEvidence EvidenceOf(const RunConfig& config, int index) { return EvidenceAt(config, index); }

}  // namespace hotfire
