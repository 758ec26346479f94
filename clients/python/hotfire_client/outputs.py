"""Per-sample detector outputs as numpy arrays, and as the table `hotfire detect` writes.

OutputsCollector appends hotfire.v1.Outputs messages (which the stream delivers in sequence
order, once each) and gives RunOutputs: the samples' sequence numbers and times, and per
detector the arrays of DetectorSeries. Doubles arrive as the very bits the server computed, so
RunOutputs equals detect's outputs.csv value for value.

RunOutputs.to_dataframe() has outputs.csv's columns (formats/outputs_csv.h): `time_ns`, then per
detector d `d.residual, d.delta, d.s1, d.s2, d.<flag_s1>, d.<flag_s2>, d.state, d.input_fault,
d.estimate, d.nis, d.covariance, d.delta_at_floor`, flags as 0/1, state and input_fault by name.

Not thread-safe; the streamer feeds a collector from its one dispatching thread.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any, Dict, Iterable, List

import numpy as np
from numpy.typing import NDArray

from ._stubs import session_service_pb2 as pb

if TYPE_CHECKING:
    import pandas

FLAG_S1 = pb.FLAG_BIT_S1
FLAG_S2 = pb.FLAG_BIT_S2
FLAG_DELTA_AT_FLOOR = pb.FLAG_BIT_DELTA_AT_FLOOR

# detector_output.h's names, indexed by the proto enums' numbers.
STATE_NAMES: Dict[int, str] = {pb.DETECTOR_STATE_WARMING_UP: "warming_up", pb.DETECTOR_STATE_CALIBRATING: "calibrating",
               pb.DETECTOR_STATE_MONITORING: "monitoring", pb.DETECTOR_STATE_DISARMED: "disarmed",
               pb.DETECTOR_STATE_INPUT_INVALID: "input_invalid"}
INPUT_FAULT_NAMES: Dict[int, str] = {pb.INPUT_FAULT_UNSPECIFIED: "none", pb.INPUT_FAULT_NOT_FINITE: "not_finite",
                     pb.INPUT_FAULT_NEGATIVE_PRESSURE_DROP: "negative_pressure_drop",
                     pb.INPUT_FAULT_NON_POSITIVE_FLOW: "non_positive_flow",
                     pb.INPUT_FAULT_TIME_NOT_INCREASING: "time_not_increasing"}

_DOUBLE_FIELDS = ("residual", "delta", "s1", "s2", "estimate", "nis", "covariance")


@dataclasses.dataclass
class DetectorOutputs:
    """One detector's outputs, one element per sample (units: DetectorInfo.residual_unit)."""
    name: str
    s1_flag: str             # physical name of flag_s1
    s2_flag: str
    residual_unit: str
    residual: NDArray[np.float64]  # in DetectorInfo.residual_unit
    delta: NDArray[np.float64]
    s1: NDArray[np.float64]  # CUSUM sums of Eq. (7)
    s2: NDArray[np.float64]
    flags: NDArray[np.uint32]  # uint32 FlagBit bits
    state: NDArray[np.int32]   # int32 DetectorStateProto values
    input_fault: NDArray[np.int32]  # int32 InputFaultProto values
    estimate: NDArray[np.float64]
    nis: NDArray[np.float64]
    covariance: NDArray[np.float64]

    @property
    def flag_s1(self) -> NDArray[np.bool_]:
        return (self.flags & FLAG_S1) != 0

    @property
    def flag_s2(self) -> NDArray[np.bool_]:
        return (self.flags & FLAG_S2) != 0

    @property
    def delta_at_floor(self) -> NDArray[np.bool_]:
        return (self.flags & FLAG_DELTA_AT_FLOOR) != 0

    @property
    def monitoring(self) -> NDArray[np.bool_]:
        """True where the detector decides (a flag elsewhere is no decision, nor its absence)."""
        return self.state == pb.DETECTOR_STATE_MONITORING

    def state_names(self) -> NDArray[np.object_]:
        return np.array([STATE_NAMES.get(int(s), "unknown") for s in self.state], dtype=object)

    def input_fault_names(self) -> NDArray[np.object_]:
        return np.array([INPUT_FAULT_NAMES.get(int(f), "unknown") for f in self.input_fault], dtype=object)


@dataclasses.dataclass
class RunOutputs:
    sequence: NDArray[np.int64]            # int64 sequence numbers (gaps where batches were rejected)
    t_ns: NDArray[np.int64]                # int64, ns on the run's sample clock
    detectors: Dict[str, DetectorOutputs]  # in configuration order

    def __len__(self) -> int:
        return len(self.t_ns)

    def __getitem__(self, name: str) -> DetectorOutputs:
        return self.detectors[name]

    def to_dataframe(self) -> pandas.DataFrame:
        """A pandas DataFrame with outputs.csv's columns, in its order."""
        import pandas as pd  # only needed here
        columns: Dict[str, NDArray[Any]] = {"time_ns": self.t_ns}
        for name, d in self.detectors.items():
            columns[name + ".residual"] = d.residual
            columns[name + ".delta"] = d.delta
            columns[name + ".s1"] = d.s1
            columns[name + ".s2"] = d.s2
            columns[name + "." + d.s1_flag] = d.flag_s1.astype(np.int8)
            columns[name + "." + d.s2_flag] = d.flag_s2.astype(np.int8)
            columns[name + ".state"] = d.state_names()
            columns[name + ".input_fault"] = d.input_fault_names()
            columns[name + ".estimate"] = d.estimate
            columns[name + ".nis"] = d.nis
            columns[name + ".covariance"] = d.covariance
            columns[name + ".delta_at_floor"] = d.delta_at_floor.astype(np.int8)
        return pd.DataFrame(columns)


class OutputsCollector:
    """Accumulates Outputs messages of a session whose detectors are `detector_infos`
    (hotfire.v1.DetectorInfo, configuration order)."""

    def __init__(self, detector_infos: Iterable[pb.DetectorInfo]) -> None:
        self._infos = list(detector_infos)
        self._t: List[NDArray[Any]] = []
        self._seq: List[NDArray[Any]] = []
        self._series: List[Dict[str, List[NDArray[Any]]]] = [{f: [] for f in _DOUBLE_FIELDS + ("flags", "state", "input_fault")}
                        for _ in self._infos]
        self.samples = 0

    def add(self, outputs: pb.Outputs) -> None:
        n = len(outputs.t_ns)
        if n == 0:
            return
        if len(outputs.detectors) != len(self._infos):
            raise ValueError("outputs from sequence %d hold %d detector series, the session has %d"
                             % (outputs.first_sequence, len(outputs.detectors), len(self._infos)))
        self._t.append(np.array(outputs.t_ns, dtype=np.int64))
        self._seq.append(np.arange(outputs.first_sequence, outputs.first_sequence + n, dtype=np.int64))
        for d, series in enumerate(outputs.detectors):
            store = self._series[d]
            for f in _DOUBLE_FIELDS:
                values = getattr(series, f)
                if len(values) != n:
                    raise ValueError("outputs from sequence %d: detector %d's %s has %d values for %d "
                                     "samples" % (outputs.first_sequence, d, f, len(values), n))
                store[f].append(np.array(values, dtype=np.float64))
            store["flags"].append(np.array(series.flags, dtype=np.uint32))
            store["state"].append(np.array(series.state, dtype=np.int32))
            store["input_fault"].append(np.array(series.input_fault, dtype=np.int32))
        self.samples += n

    def result(self) -> RunOutputs:
        def cat(chunks: List[NDArray[Any]], dtype: type) -> NDArray[Any]:
            return np.concatenate(chunks) if chunks else np.zeros(0, dtype=dtype)
        detectors: Dict[str, DetectorOutputs] = {}
        for info, store in zip(self._infos, self._series):
            arrays = {f: cat(store[f], np.float64) for f in _DOUBLE_FIELDS}
            detectors[info.name] = DetectorOutputs(
                name=info.name, s1_flag=info.s1_flag, s2_flag=info.s2_flag,
                residual_unit=info.residual_unit, flags=cat(store["flags"], np.uint32),
                state=cat(store["state"], np.int32), input_fault=cat(store["input_fault"], np.int32),
                **arrays)
        return RunOutputs(sequence=cat(self._seq, np.int64), t_ns=cat(self._t, np.int64),
                          detectors=detectors)
