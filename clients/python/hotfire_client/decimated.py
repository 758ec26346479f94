"""DecimatedSeries: a watch's decimated outputs gathered into numpy arrays, one row per bucket.

The server decimates a watched session to at most max_points_per_second per series: each
bucket of consecutive samples carries its time span, its sample count, and per detector the
min and max of the residual, delta, S1 and S2 (NaN samples skipped; NaN when the whole bucket
was NaN), the OR of the flag bits and the least-monitoring state seen (see
proto/hotfire/v1/session_service.proto, DecimatedOutputs). Flag and state changes and alarm
events come exact in their own messages; this class is for drawing and summarising.

Not thread-safe; feed it from the thread iterating the Watch.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Dict, Iterable, List, Sequence, Tuple

import numpy as np
from numpy.typing import NDArray

from ._stubs import session_service_pb2 as pb
from .outputs import STATE_NAMES

if TYPE_CHECKING:
    import pandas

_SERIES = ("residual", "delta", "s1", "s2")


class DecimatedSeries:
    """Accumulates hotfire.v1.DecimatedOutputs messages.

    series = DecimatedSeries.from_session(first_session_message)
    for kind, value in watch:
        if kind == "outputs":
            series.add(value)
    series.detector("rls_c")["residual_max"], series.to_dataframe("rls_c")
    """

    def __init__(self, detector_names: Iterable[str], channel_names: Iterable[str] = ()) -> None:
        self.detector_names = list(detector_names)
        self.channel_names = list(channel_names)
        self._t_start: List[int] = []
        self._t_end: List[int] = []
        self._samples: List[int] = []
        self._det: List[Dict[str, List[Any]]] = [{key: [] for key in self._keys()} for _ in self.detector_names]
        self._inputs: List[Dict[str, List[float]]] = [{"min": [], "max": []} for _ in self.channel_names]

    @classmethod
    def from_session(cls, session: pb.Session, channel_names: Iterable[str] = ()) -> DecimatedSeries:
        """From the hotfire.v1.Session a watch sends first (its detectors, in order); with
        include_inputs, also give the configuration's channel names, in order."""
        return cls([d.name for d in session.detectors], channel_names)

    @staticmethod
    def _keys() -> List[str]:
        return [s + "_min" for s in _SERIES] + [s + "_max" for s in _SERIES] + ["flags", "state"]

    def add(self, outputs: pb.DecimatedOutputs) -> None:
        """One DecimatedOutputs message (its buckets are appended in order)."""
        n = len(outputs.t_start_ns)
        self._t_start.extend(outputs.t_start_ns)
        self._t_end.extend(outputs.t_end_ns)
        self._samples.extend(outputs.samples)
        for d, acc in enumerate(self._det):
            det = outputs.detectors[d] if d < len(outputs.detectors) else None
            for s in _SERIES:
                env = getattr(det, s) if det is not None else None
                acc[s + "_min"].extend(_padded(env.min if env is not None else (), n, np.nan))
                acc[s + "_max"].extend(_padded(env.max if env is not None else (), n, np.nan))
            acc["flags"].extend(_padded(det.flags if det is not None else (), n, 0))
            acc["state"].extend(_padded(det.state if det is not None else (), n, 0))
        for c, acc in enumerate(self._inputs):
            env = outputs.inputs[c] if c < len(outputs.inputs) else None
            acc["min"].extend(_padded(env.min if env is not None else (), n, np.nan))
            acc["max"].extend(_padded(env.max if env is not None else (), n, np.nan))

    def __len__(self) -> int:
        return len(self._t_start)

    @property
    def t_start_ns(self) -> NDArray[np.int64]:
        return np.asarray(self._t_start, dtype=np.int64)

    @property
    def t_end_ns(self) -> NDArray[np.int64]:
        return np.asarray(self._t_end, dtype=np.int64)

    @property
    def samples(self) -> NDArray[np.int64]:
        return np.asarray(self._samples, dtype=np.int64)

    def detector(self, name: str) -> Dict[str, NDArray[Any]]:
        """{residual_min, residual_max, delta_min, ..., s2_max: float64; flags: uint32; state:
        the DetectorStateProto numbers; state_name: their names} for detector `name`."""
        acc = self._det[self.detector_names.index(name)]
        out: Dict[str, NDArray[Any]] = {k: np.asarray(v, dtype=np.float64) for k, v in acc.items() if k not in ("flags", "state")}
        out["flags"] = np.asarray(acc["flags"], dtype=np.uint32)
        out["state"] = np.asarray(acc["state"], dtype=np.int32)
        out["state_name"] = np.array([STATE_NAMES.get(int(s), str(s)) for s in acc["state"]], dtype=object)
        return out

    def inputs(self, channel: str) -> Tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(min, max) arrays of channel `channel` (empty unless the watch asked for inputs)."""
        acc = self._inputs[self.channel_names.index(channel)]
        return np.asarray(acc["min"], dtype=np.float64), np.asarray(acc["max"], dtype=np.float64)

    def to_dataframe(self, name: str) -> pandas.DataFrame:
        """One detector's buckets as a pandas DataFrame: t_start_ns, t_end_ns, samples, then the
        detector's columns."""
        import pandas as pd

        frame: Dict[str, NDArray[Any]] = {"t_start_ns": self.t_start_ns, "t_end_ns": self.t_end_ns, "samples": self.samples}
        frame.update(self.detector(name))
        return pd.DataFrame(frame)


def _padded(values: Sequence[Any], n: int, fill: Any) -> List[Any]:
    """`values` as a list of length n (a message may leave a series out: filled with `fill`)."""
    values = list(values)
    if len(values) >= n:
        return values[:n]
    return values + [fill] * (n - len(values))
