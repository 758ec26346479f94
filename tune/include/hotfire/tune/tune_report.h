// The tune report, for people (Markdown) and for tools (JSON): per detector the chosen values,
// the false-alarm promise with its evidence (empirical rate on the data, bootstrap 5-95 %
// interval, Gaussian run-length theory and its calibration), the design-fault delays and the
// smallest step and ramp detected within 0.5 s and 2 s; skipped and refused detectors with why.
//
// Units: residual SI units (as the detector's residual), seconds, false alarms per hour of armed
// time. Pure functions; thread-compatible.
#ifndef HOTFIRE_TUNE_TUNE_REPORT_H_
#define HOTFIRE_TUNE_TUNE_REPORT_H_

#include <string>
#include <vector>

#include "hotfire/tune/tuner.h"

namespace hotfire::tune {

struct ReportInputs {
  std::string config_path;
  std::vector<std::string> recordings;
  double elapsed_s = 0.0;  // wall time of the tuning
};

std::string ReportMarkdown(const TuneResult& result, const ReportInputs& inputs);
std::string ReportJson(const TuneResult& result, const ReportInputs& inputs);

}  // namespace hotfire::tune

#endif  // HOTFIRE_TUNE_TUNE_REPORT_H_
