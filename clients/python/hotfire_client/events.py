"""Alarm events and episodes as dataclasses.

AlarmEvent mirrors hotfire.v1.AlarmEvent (times in ns on the run's sample clock, `time` the
server's wall clock as a UTC datetime). Episode is one line of `hotfire detect`'s episodes.csv:
detector, direction ("s1" above +delta, "s2" below -delta), the flag's physical name and the
first and last flagged sample. episodes_from_events builds them from a run's events the way
detect writes them, so that the two compare equal.
"""

from __future__ import annotations

import dataclasses
import datetime
from typing import Dict, Iterable, List, Optional, Tuple, Union

from ._stubs import session_service_pb2 as pb

_KINDS = {pb.AlarmEvent.KIND_RAISED: "raised", pb.AlarmEvent.KIND_CLEARED: "cleared",
          pb.AlarmEvent.KIND_ACKNOWLEDGED: "acknowledged"}
_DIRECTIONS = {pb.AlarmEvent.DIRECTION_S1: "s1", pb.AlarmEvent.DIRECTION_S2: "s2"}


@dataclasses.dataclass(frozen=True)
class AlarmEvent:
    """The start ("raised"), end ("cleared") or acknowledgement of an alarm episode."""
    id: int                  # per session, from 1, increasing
    kind: str                # "raised", "cleared", "acknowledged" ("unknown" for a newer kind)
    detector: int            # index in the configuration
    detector_name: str
    direction: str           # "s1", "s2" ("" if unspecified)
    flag: str                # physical flag name, e.g. "p_out_below_model"
    start_ns: int            # first flagged sample of the episode
    end_ns: int              # cleared: last flagged sample; otherwise start_ns
    decided_ns: int
    decided_sequence: int
    episode_event_id: int    # cleared, acknowledged: id of the episode's raised event
    acknowledged_by: str = ""
    note: str = ""
    time: Optional[datetime.datetime] = None  # UTC wall clock when the server produced it

    @classmethod
    def from_proto(cls, event: pb.AlarmEvent) -> AlarmEvent:
        time: Optional[datetime.datetime] = None
        if event.HasField("time"):
            time = event.time.ToDatetime().replace(tzinfo=datetime.timezone.utc)
        return cls(id=event.id, kind=_KINDS.get(event.kind, "unknown"), detector=event.detector,
                   detector_name=event.detector_name, direction=_DIRECTIONS.get(event.direction, ""),
                   flag=event.flag, start_ns=event.start_ns, end_ns=event.end_ns,
                   decided_ns=event.decided_ns, decided_sequence=event.decided_sequence,
                   episode_event_id=event.episode_event_id, acknowledged_by=event.acknowledged_by,
                   note=event.note, time=time)


@dataclasses.dataclass(frozen=True)
class Episode:
    """An alarm episode as in episodes.csv. Compares on those five fields only."""
    detector: str
    direction: str           # "s1" or "s2"
    flag: str
    start_ns: int
    end_ns: int
    raised_event_id: int = dataclasses.field(default=0, compare=False)
    acknowledged_by: Tuple[str, ...] = dataclasses.field(default=(), compare=False)

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) / 1e9


def episodes_from_events(events: Iterable[Union[AlarmEvent, pb.AlarmEvent]]) -> List[Episode]:
    """The ended episodes of `events` (AlarmEvent or proto), in detect's order: one per cleared
    event, in event order, then stably sorted by start time. Acknowledgements are attached."""
    converted: List[AlarmEvent] = [e if isinstance(e, AlarmEvent) else AlarmEvent.from_proto(e) for e in events]
    acknowledged: Dict[int, List[str]] = {}
    for e in converted:
        if e.kind == "acknowledged":
            acknowledged.setdefault(e.episode_event_id, []).append(e.acknowledged_by)
    episodes = [Episode(e.detector_name, e.direction, e.flag, e.start_ns, e.end_ns,
                        raised_event_id=e.episode_event_id,
                        acknowledged_by=tuple(acknowledged.get(e.episode_event_id, ())))
                for e in converted if e.kind == "cleared" and e.direction in ("s1", "s2")]
    episodes.sort(key=lambda ep: ep.start_ns)  # list.sort is stable
    return episodes
