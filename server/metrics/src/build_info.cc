#include "hotfire/metrics/build_info.h"

#include "prometheus/gauge.h"

namespace hotfire::metrics {

void RegisterBuildInfo(prometheus::Registry& registry, const std::string& version) {
  prometheus::BuildGauge()
      .Name("hotfire_build_info")
      .Help("The running build of hotfired; always 1")
      .Register(registry)
      .Add({{"version", version}})
      .Set(1);
}

}  // namespace hotfire::metrics
