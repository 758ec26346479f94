// hotfire_build_info{version="..."} 1: the running build, to join with other series
// (e.g. `hotfire_build_info * on(instance) group_left ...`) and to see a deploy happen.
#ifndef HOTFIRE_METRICS_BUILD_INFO_H_
#define HOTFIRE_METRICS_BUILD_INFO_H_

#include <string>

#include "prometheus/registry.h"

namespace hotfire::metrics {

// Registers the gauge in `registry` (once per registry).
void RegisterBuildInfo(prometheus::Registry& registry, const std::string& version);

}  // namespace hotfire::metrics

#endif  // HOTFIRE_METRICS_BUILD_INFO_H_
