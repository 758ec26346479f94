#include "hotfire/tune/tune_report.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "google/protobuf/struct.pb.h"
#include "google/protobuf/util/json_util.h"

namespace hotfire::tune {
namespace {

std::string Size(double x) { return std::isfinite(x) ? absl::StrFormat("%.4g", x) : "not within 100 std"; }

}  // namespace

std::string ReportMarkdown(const TuneResult& result, const ReportInputs& inputs) {
  std::string md = "# hotfire tune report\n\n";
  absl::StrAppendFormat(&md, "- base configuration: `%s`\n- fault-free recordings: %s\n", inputs.config_path,
                        absl::StrJoin(inputs.recordings, ", ", [](std::string* out, const std::string& r) {
                          absl::StrAppend(out, "`", r, "`");
                        }));
  absl::StrAppendFormat(&md, "- target: %g false alarms per hour of armed time, at %g Hz\n",
                        result.target_false_alarms_per_hour, result.sample_rate_hz);
  absl::StrAppendFormat(&md, "- tuning took %.1f s\n\n", inputs.elapsed_s);
  md +=
      "Rates are per hour of armed time (armed, valid input, delta ready). *Empirical*: alarm episodes of the "
      "chosen setting on the recordings. *Bootstrap*: moving-block resamples of the armed residual, 5-95 %. "
      "*Theory*: Gaussian CUSUM run length (Markov chain) with the residual's long-run variance ratio, times the "
      "calibration factor measured on the data at smaller lambda. Delays and sizes are in the residual's unit "
      "(ramps per second).\n\n";
  for (const DetectorTuning& t : result.detectors) {
    absl::StrAppendFormat(&md, "## %s (%s)\n\n", t.name, t.kind);
    if (!t.skip_reason.empty()) {
      absl::StrAppendFormat(&md, "Skipped: %s.\n\n", t.skip_reason);
      continue;
    }
    if (!t.refusal.empty()) {
      absl::StrAppendFormat(&md, "**Refused**: %s.\n\n", t.refusal);
      continue;
    }
    md += "| setting | value |\n|---|---|\n";
    absl::StrAppendFormat(&md, "| delta.t_det | %g |\n| delta.theta | %d samples |\n| delta.alpha | %g |\n",
                          t.delta.t_det, t.delta.theta_samples, t.delta.alpha);
    absl::StrAppendFormat(&md, "| delta.floor | %.4g |\n| cusum.lambda | %.4g |\n", t.delta.floor, t.cusum.lambda);
    if (t.forgetting_factor) absl::StrAppendFormat(&md, "| rls.forgetting_factor | %g |\n", *t.forgetting_factor);
    if (t.reference_samples) absl::StrAppendFormat(&md, "| rls.reference | %d samples |\n", *t.reference_samples);
    md += "\n| false alarms per hour | value |\n|---|---|\n";
    absl::StrAppendFormat(&md, "| promised (theory x calibration) | %.3g |\n", t.promised_rate_per_hour);
    absl::StrAppendFormat(&md, "| theory (white-noise CUSUM, v = %.3g) | %.3g |\n", t.variance_ratio,
                          t.theory_rate_per_hour);
    absl::StrAppendFormat(&md, "| calibration factor | %.3g |\n", t.calibration_factor);
    absl::StrAppendFormat(&md, "| empirical | %.3g (%d in %.3g h) |\n", t.empirical_rate_per_hour, t.empirical_episodes,
                          t.monitoring_hours);
    absl::StrAppendFormat(&md, "| bootstrap 5-95 %% | %.3g - %.3g (mean %.3g; %d resamples, blocks of %d) |\n\n",
                          t.bootstrap_low, t.bootstrap_high, t.bootstrap_mean, t.bootstrap_replicates,
                          t.bootstrap_block_samples);
    absl::StrAppendFormat(&md, "lambda: %.4g from the theory, %.4g from the data (the larger is used).\n\n",
                          t.lambda_theory, t.lambda_data);
    md += "| detection | step | ramp (per s) |\n|---|---|---|\n";
    absl::StrAppendFormat(&md, "| design fault | %.4g, mean delay %.3g s | %.4g, mean delay %.3g s |\n", t.design_step,
                          t.mean_step_delay_s, t.design_ramp_per_s, t.mean_ramp_delay_s);
    absl::StrAppendFormat(&md, "| smallest flagged within 0.5 s (90 %% of positions) | %s | %s |\n",
                          Size(t.minimum.step_within_0_5_s), Size(t.minimum.ramp_within_0_5_s));
    absl::StrAppendFormat(&md, "| smallest flagged within 2 s (90 %% of positions) | %s | %s |\n",
                          Size(t.minimum.step_within_2_s), Size(t.minimum.ramp_within_2_s));
    absl::StrAppendFormat(&md,
                          "\nResidual std %.4g, long-run variance ratio %.3g (Bartlett lag %d); %d threshold "
                          "candidates over %d residual generator run(s).\n",
                          t.residual_std, t.variance_ratio, t.bartlett_lag, t.candidates, t.generator_settings);
    for (const std::string& note : t.notes) absl::StrAppend(&md, "\nNote: ", note, ".\n");
    md += "\n";
  }
  return md;
}

namespace {

namespace pbuf = ::google::protobuf;

// One JSON value; a non-finite number (a rate not measured, a size not reached) is null.
pbuf::Value Num(double x) {
  pbuf::Value v;
  if (std::isfinite(x)) {
    v.set_number_value(x);
  } else {
    v.set_null_value(pbuf::NULL_VALUE);
  }
  return v;
}
pbuf::Value Str(const std::string& text) {
  pbuf::Value v;
  v.set_string_value(text);
  return v;
}
pbuf::Value Bool(bool b) {
  pbuf::Value v;
  v.set_bool_value(b);
  return v;
}
pbuf::Value List(const std::vector<std::string>& items) {
  pbuf::Value v;
  for (const std::string& item : items) *v.mutable_list_value()->add_values() = Str(item);
  return v;
}

// A JSON object from (key, value) pairs.
pbuf::Value Object(std::initializer_list<std::pair<const char*, pbuf::Value>> fields) {
  pbuf::Value v;
  auto& map = *v.mutable_struct_value()->mutable_fields();
  for (const auto& [key, value] : fields) map[key] = value;
  return v;
}

pbuf::Value DetectorJson(const DetectorTuning& t) {
  pbuf::Value d =
      Object({{"name", Str(t.name)}, {"kind", Str(t.kind)}, {"tuned", Bool(t.tuned)}, {"notes", List(t.notes)}});
  auto& fields = *d.mutable_struct_value()->mutable_fields();
  if (!t.skip_reason.empty()) fields["skipped"] = Str(t.skip_reason);
  if (!t.refusal.empty()) fields["refused"] = Str(t.refusal);
  if (!t.tuned) return d;
  pbuf::Value chosen = Object({{"t_det", Num(t.delta.t_det)},
                               {"theta_samples", Num(static_cast<double>(t.delta.theta_samples))},
                               {"alpha", Num(t.delta.alpha)},
                               {"floor", Num(t.delta.floor)},
                               {"lambda", Num(t.cusum.lambda)}});
  auto& chosen_fields = *chosen.mutable_struct_value()->mutable_fields();
  if (t.forgetting_factor) chosen_fields["forgetting_factor"] = Num(*t.forgetting_factor);
  if (t.reference_samples) chosen_fields["reference_samples"] = Num(static_cast<double>(*t.reference_samples));
  fields["chosen"] = chosen;
  fields["false_alarms_per_hour"] = Object({{"promised", Num(t.promised_rate_per_hour)},
                                            {"theory", Num(t.theory_rate_per_hour)},
                                            {"calibration_factor", Num(t.calibration_factor)},
                                            {"empirical", Num(t.empirical_rate_per_hour)},
                                            {"empirical_episodes", Num(static_cast<double>(t.empirical_episodes))},
                                            {"armed_hours", Num(t.monitoring_hours)},
                                            {"bootstrap_mean", Num(t.bootstrap_mean)},
                                            {"bootstrap_p05", Num(t.bootstrap_low)},
                                            {"bootstrap_p95", Num(t.bootstrap_high)},
                                            {"bootstrap_replicates", Num(static_cast<double>(t.bootstrap_replicates))},
                                            {"bootstrap_block_samples", Num(static_cast<double>(t.bootstrap_block_samples))},
                                            {"theory_based", Bool(t.theory_based)}});
  fields["lambda_theory"] = Num(t.lambda_theory);
  fields["lambda_data"] = Num(t.lambda_data);
  fields["residual_std"] = Num(t.residual_std);
  fields["variance_ratio"] = Num(t.variance_ratio);
  fields["bartlett_lag"] = Num(static_cast<double>(t.bartlett_lag));
  fields["design"] = Object({{"step", Num(t.design_step)},
                             {"ramp_per_s", Num(t.design_ramp_per_s)},
                             {"mean_step_delay_s", Num(t.mean_step_delay_s)},
                             {"mean_ramp_delay_s", Num(t.mean_ramp_delay_s)}});
  fields["smallest_detected"] = Object({{"step_within_0_5_s", Num(t.minimum.step_within_0_5_s)},
                                        {"step_within_2_s", Num(t.minimum.step_within_2_s)},
                                        {"ramp_within_0_5_s", Num(t.minimum.ramp_within_0_5_s)},
                                        {"ramp_within_2_s", Num(t.minimum.ramp_within_2_s)}});
  fields["candidates"] = Num(t.candidates);
  fields["generator_settings"] = Num(t.generator_settings);
  return d;
}

}  // namespace

// Built as a google.protobuf.Struct and printed by protobuf's JSON printer: its escaping and
// number formatting, not a hand-written one.
std::string ReportJson(const TuneResult& result, const ReportInputs& inputs) {
  pbuf::Value detectors;
  for (const DetectorTuning& t : result.detectors) *detectors.mutable_list_value()->add_values() = DetectorJson(t);
  const pbuf::Value report = Object({{"config", Str(inputs.config_path)},
                                     {"recordings", List(inputs.recordings)},
                                     {"target_false_alarms_per_hour", Num(result.target_false_alarms_per_hour)},
                                     {"sample_rate_hz", Num(result.sample_rate_hz)},
                                     {"elapsed_s", Num(inputs.elapsed_s)},
                                     {"detectors", detectors}});
  pbuf::util::JsonPrintOptions options;
  options.add_whitespace = true;
  std::string json;
  (void)pbuf::util::MessageToJsonString(report.struct_value(), &json, options);
  return json;
}

}  // namespace hotfire::tune
