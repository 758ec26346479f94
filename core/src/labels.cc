#include "hotfire/labels.h"

namespace hotfire {

std::string_view LabelKindName(LabelKind kind) {
  switch (kind) {
    case LabelKind::kFault: return "fault";
    case LabelKind::kCommandedTransient: return "commanded_transient";
    case LabelKind::kNuisance: return "nuisance";
  }
  return "unknown";
}

}  // namespace hotfire
