// Per-sample detector outputs (hotfire::DetectorOutput) as hotfire.v1.Outputs messages and
// back: the service packs them, clients unpack them. Lossless: every double travels as the same
// bits (NaN included), flags as FlagBit bits, states and input faults as their enums, so a
// client's outputs CSV equals the offline tool's byte for byte.
//
// Free functions; thread-compatible.
#ifndef HOTFIRE_FORMATS_OUTPUTS_PROTO_H_
#define HOTFIRE_FORMATS_OUTPUTS_PROTO_H_

#include <cstdint>
#include <span>
#include <vector>

#include "absl/status/statusor.h"
#include "hotfire/detector_output.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::formats {

v1::DetectorStateProto DetectorStateToProto(DetectorState state);
// UNSPECIFIED, or a value unknown to this build: false, *state left alone (never guessed).
bool DetectorStateFromProto(int value, DetectorState* state);
v1::InputFaultProto InputFaultToProto(InputFault fault);
bool InputFaultFromProto(int value, InputFault* fault);

// FlagBit bits of one output: S1, S2, delta at floor.
uint32_t FlagBits(const DetectorOutput& output);

// Appends samples to `out`: t_ns[i] and rows[i * detectors + d] (row-major, as
// RunMonitor::StepBatch writes them). `out` must be empty or already hold `detectors` series;
// the first call sets out->first_sequence if out is empty.
void AppendOutputs(int64_t first_sequence, std::span<const int64_t> t_ns, std::span<const DetectorOutput> rows,
                   int detectors, v1::Outputs* out);

// The samples of an Outputs message, row-major (t_ns.size() * detectors). INVALID_ARGUMENT if
// the series count is not `detectors`, if an array's length differs from t_ns' (naming the
// detector index and the field), or an enum value is unknown.
absl::StatusOr<std::vector<DetectorOutput>> OutputsFromProto(const v1::Outputs& outputs, int detectors);

}  // namespace hotfire::formats

#endif  // HOTFIRE_FORMATS_OUTPUTS_PROTO_H_
