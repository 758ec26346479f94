#include "hotfire/formats/outputs_proto.h"

#include <cstddef>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace hotfire::formats {

v1::DetectorStateProto DetectorStateToProto(DetectorState state) {
  switch (state) {
    case DetectorState::kWarmingUp: return v1::DETECTOR_STATE_WARMING_UP;
    case DetectorState::kCalibrating: return v1::DETECTOR_STATE_CALIBRATING;
    case DetectorState::kMonitoring: return v1::DETECTOR_STATE_MONITORING;
    case DetectorState::kDisarmed: return v1::DETECTOR_STATE_DISARMED;
    case DetectorState::kInputInvalid: return v1::DETECTOR_STATE_INPUT_INVALID;
  }
  return v1::DETECTOR_STATE_UNSPECIFIED;
}

bool DetectorStateFromProto(int value, DetectorState* state) {
  switch (value) {
    case v1::DETECTOR_STATE_WARMING_UP: *state = DetectorState::kWarmingUp; return true;
    case v1::DETECTOR_STATE_CALIBRATING: *state = DetectorState::kCalibrating; return true;
    case v1::DETECTOR_STATE_MONITORING: *state = DetectorState::kMonitoring; return true;
    case v1::DETECTOR_STATE_DISARMED: *state = DetectorState::kDisarmed; return true;
    case v1::DETECTOR_STATE_INPUT_INVALID: *state = DetectorState::kInputInvalid; return true;
    default: return false;
  }
}

v1::InputFaultProto InputFaultToProto(InputFault fault) {
  switch (fault) {
    case InputFault::kNone: return v1::INPUT_FAULT_UNSPECIFIED;
    case InputFault::kNotFinite: return v1::INPUT_FAULT_NOT_FINITE;
    case InputFault::kNegativePressureDrop: return v1::INPUT_FAULT_NEGATIVE_PRESSURE_DROP;
    case InputFault::kNonPositiveFlow: return v1::INPUT_FAULT_NON_POSITIVE_FLOW;
    case InputFault::kTimeNotIncreasing: return v1::INPUT_FAULT_TIME_NOT_INCREASING;
  }
  return v1::INPUT_FAULT_UNSPECIFIED;
}

bool InputFaultFromProto(int value, InputFault* fault) {
  switch (value) {
    case v1::INPUT_FAULT_UNSPECIFIED: *fault = InputFault::kNone; return true;
    case v1::INPUT_FAULT_NOT_FINITE: *fault = InputFault::kNotFinite; return true;
    case v1::INPUT_FAULT_NEGATIVE_PRESSURE_DROP: *fault = InputFault::kNegativePressureDrop; return true;
    case v1::INPUT_FAULT_NON_POSITIVE_FLOW: *fault = InputFault::kNonPositiveFlow; return true;
    case v1::INPUT_FAULT_TIME_NOT_INCREASING: *fault = InputFault::kTimeNotIncreasing; return true;
    default: return false;
  }
}

uint32_t FlagBits(const DetectorOutput& output) {
  constexpr uint32_t kS1 = v1::FLAG_BIT_S1, kS2 = v1::FLAG_BIT_S2, kFloor = v1::FLAG_BIT_DELTA_AT_FLOOR;
  return (output.flag_s1 ? kS1 : 0u) | (output.flag_s2 ? kS2 : 0u) | (output.delta_at_floor ? kFloor : 0u);
}

namespace {

// Grows `field` by n and returns where the new values go: the row loop below then writes
// through plain pointers instead of one bounds-checked Add per value.
template <typename T>
T* Extend(google::protobuf::RepeatedField<T>* field, int n) {
  field->Reserve(field->size() + n);
  return field->AddNAlreadyReserved(n);
}

}  // namespace

void AppendOutputs(int64_t first_sequence, std::span<const int64_t> t_ns, std::span<const DetectorOutput> rows,
                   int detectors, v1::Outputs* out) {
  if (out->t_ns_size() == 0 && out->detectors_size() == 0) out->set_first_sequence(first_sequence);
  while (out->detectors_size() < detectors) out->add_detectors();
  const int n = static_cast<int>(t_ns.size());
  out->mutable_t_ns()->Add(t_ns.begin(), t_ns.end());
  if (n == 0) return;
  for (int d = 0; d < detectors; ++d) {
    v1::DetectorSeries& series = *out->mutable_detectors(d);
    double* residual = Extend(series.mutable_residual(), n);
    double* delta = Extend(series.mutable_delta(), n);
    double* s1 = Extend(series.mutable_s1(), n);
    double* s2 = Extend(series.mutable_s2(), n);
    uint32_t* flags = Extend(series.mutable_flags(), n);
    int* state = Extend(series.mutable_state(), n);
    int* input_fault = Extend(series.mutable_input_fault(), n);
    double* estimate = Extend(series.mutable_estimate(), n);
    double* nis = Extend(series.mutable_nis(), n);
    double* covariance = Extend(series.mutable_covariance(), n);
    const DetectorOutput* o = rows.data() + d;
    for (int i = 0; i < n; ++i, o += detectors) {
      residual[i] = o->residual;
      delta[i] = o->delta;
      s1[i] = o->s1;
      s2[i] = o->s2;
      flags[i] = FlagBits(*o);
      state[i] = DetectorStateToProto(o->state);
      input_fault[i] = InputFaultToProto(o->input_fault);
      estimate[i] = o->estimate;
      nis[i] = o->nis;
      covariance[i] = o->covariance;
    }
  }
}

absl::StatusOr<std::vector<DetectorOutput>> OutputsFromProto(const v1::Outputs& outputs, int detectors) {
  if (outputs.detectors_size() != detectors) {
    return absl::InvalidArgumentError(absl::StrCat("outputs: ", outputs.detectors_size(),
                                                   " detector series, expected ", detectors));
  }
  const int n = outputs.t_ns_size();
  for (int d = 0; d < detectors; ++d) {
    const v1::DetectorSeries& s = outputs.detectors(d);
    const std::pair<const char*, int> sizes[] = {
        {"residual", s.residual_size()}, {"delta", s.delta_size()},     {"s1", s.s1_size()},
        {"s2", s.s2_size()},             {"flags", s.flags_size()},     {"state", s.state_size()},
        {"input_fault", s.input_fault_size()}, {"estimate", s.estimate_size()}, {"nis", s.nis_size()},
        {"covariance", s.covariance_size()}};
    for (const auto& [field, size] : sizes) {
      if (size != n) {
        return absl::InvalidArgumentError(absl::StrCat("outputs.detectors[", d, "].", field, ": ", size,
                                                       " values for ", n, " samples"));
      }
    }
  }
  std::vector<DetectorOutput> rows(static_cast<size_t>(n) * detectors);
  for (int d = 0; d < detectors; ++d) {
    const v1::DetectorSeries& s = outputs.detectors(d);
    for (int i = 0; i < n; ++i) {
      DetectorOutput& o = rows[static_cast<size_t>(i) * detectors + d];
      o.residual = s.residual(i);
      o.delta = s.delta(i);
      o.s1 = s.s1(i);
      o.s2 = s.s2(i);
      const uint32_t flags = s.flags(i);
      o.flag_s1 = (flags & v1::FLAG_BIT_S1) != 0;
      o.flag_s2 = (flags & v1::FLAG_BIT_S2) != 0;
      o.delta_at_floor = (flags & v1::FLAG_BIT_DELTA_AT_FLOOR) != 0;
      if (!DetectorStateFromProto(s.state(i), &o.state)) {
        return absl::InvalidArgumentError(
            absl::StrCat("outputs.detectors[", d, "].state[", i, "]: unknown state ", s.state(i)));
      }
      if (!InputFaultFromProto(s.input_fault(i), &o.input_fault)) {
        return absl::InvalidArgumentError(
            absl::StrCat("outputs.detectors[", d, "].input_fault[", i, "]: unknown fault ", s.input_fault(i)));
      }
      o.estimate = s.estimate(i);
      o.nis = s.nis(i);
      o.covariance = s.covariance(i);
    }
  }
  return rows;
}

}  // namespace hotfire::formats
