"""KeptRun: a live run that outlives the server instance holding its session ("keep the run").

    with client.keep_run("bench3-run17", "configs/reference_run.json",
                         servers=["hotfired-b:50051"], on_event=print) as run:
        for t_ns, columns in acquisition():         # numpy arrays, as Streamer.send takes them
            run.send(t_ns, columns)
    summary = run.summary                           # closed on leaving the block

The client holds every sample sent since T0 (bounded: max_bytes, counted 8 bytes a time and a
value; a batch past it raises RESOURCE_EXHAUSTED and is not sent, nothing is dropped), and the
arming commands between them. When the session is lost (HotfireError.session_lost: its
instance died and another answered, or it restarted without --data_dir) or its server stays
unreachable for move_after_s, the run moves: a new session for the same run id on the next
server (the client's address first, then `servers`, round again; with one address, a proxy
routes the run to a live instance), every kept sample sent again in order with the armings at
their places; then the run goes on. The detectors are deterministic: the new session's outputs
are the lost one's, bit for bit.

What the callbacks and the result get stays exactly once across moves: outputs already
delivered are dropped; an alarm event already delivered (same kind, detector, direction and
start) is suppressed, and new ones carry the run's own ids (the first session's, then on from
the highest); every acknowledgement of the run (made with acknowledge(), or by an operator
elsewhere, as its event came on the stream) is made again in the new session once it raises
the episode, so that the new server's record holds it too. The same rules as the C++
client::KeptRun (clients/client/include/hotfire/client/kept_run.h, docs/python-client.md).

send, arm, acknowledge, finish and close are called from one thread; callbacks run on the
streamer's thread, as Streamer's do.
"""

from __future__ import annotations

import dataclasses
import functools
import threading
import time
from types import TracebackType
from typing import TYPE_CHECKING, Any, Callable, Dict, List, Literal, Mapping, Optional, Sequence, Tuple, Type, TypeVar

import grpc
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._stubs import session_service_pb2 as pb
from .errors import HotfireError, failed_precondition, invalid_argument
from .events import AlarmEvent
from .files import ConfigLike
from .outputs import OutputsCollector
from .streamer import StreamResult, StreamStats, Streamer, _trim_outputs

if TYPE_CHECKING:
    from .client import Client, RunSummary, Session

# (detector, direction, start_ns): an episode, the same in every session of a run.
Episode = Tuple[int, str, int]
T = TypeVar("T")
_TRANSIENT = (grpc.StatusCode.UNAVAILABLE, grpc.StatusCode.DEADLINE_EXCEEDED)


@dataclasses.dataclass
class RunMove:
    """One move of a kept run: why, from which session, to which server and session."""
    move: int                 # 1 first
    why: HotfireError
    lost_session: str
    target: str
    session: pb.Session
    samples_resent: int


class _Ack:
    def __init__(self, episode: Episode, by: str, note: str, made_in_session: int) -> None:
        self.episode, self.by, self.note, self.made_in_session = episode, by, note, made_in_session


class AlarmLedger:
    """The events a kept run delivered, across its sessions (see the module's documentation).
    Not thread-safe: KeptRun holds its lock around it."""

    def __init__(self) -> None:
        self.sessions = 0
        self.suppressed = 0
        self.last_session_event_id = 0
        self._delivered: Dict[Tuple[str, int, str, int, str, str], int] = {}
        self._raised_by_run_id: Dict[int, Episode] = {}
        self._raised_run_id: Dict[Episode, int] = {}
        self._raised_in_session: Dict[Episode, int] = {}
        self._acks: List[_Ack] = []
        self._last_run_id = 0

    @staticmethod
    def _episode(e: AlarmEvent) -> Episode:
        return (e.detector, e.direction, e.start_ns)

    def begin_session(self) -> None:
        self.sessions += 1
        self._raised_in_session = {}
        self.last_session_event_id = 0

    def admit(self, e: AlarmEvent) -> Optional[AlarmEvent]:
        """The event as the caller should see it (run ids), or None when delivered before."""
        self.last_session_event_id = max(self.last_session_event_id, e.id)
        episode = self._episode(e)
        if e.kind == "raised":
            self._raised_in_session[episode] = e.id
        if e.kind == "acknowledged":
            for a in self._acks:
                if a.episode == episode and a.by == e.acknowledged_by and a.note == e.note:
                    a.made_in_session = self.sessions
                    break
            else:
                self._acks.append(_Ack(episode, e.acknowledged_by, e.note, self.sessions))
        ack = e.kind == "acknowledged"
        key = (e.kind, e.detector, e.direction, e.start_ns, e.acknowledged_by if ack else "", e.note if ack else "")
        if key in self._delivered:
            self.suppressed += 1
            return None
        run_id = max(e.id, self._last_run_id + 1) if self.sessions == 0 else self._last_run_id + 1
        self._last_run_id = run_id
        episode_event_id = self._raised_run_id.get(episode, 0) if e.episode_event_id else 0
        self._delivered[key] = run_id
        if e.kind == "raised":
            self._raised_by_run_id[run_id] = episode
            self._raised_run_id[episode] = run_id
        return dataclasses.replace(e, id=run_id, episode_event_id=episode_event_id)

    def take_acks_for(self, raised: AlarmEvent) -> List[Tuple[int, str, str]]:
        """(session event id, by, note) of the acknowledgements of `raised` (a RAISED event of
        the current session) not yet made in it; each handed out once per session."""
        if raised.kind != "raised":
            return []
        due = []
        for a in self._acks:
            if a.episode == self._episode(raised) and a.made_in_session != self.sessions:
                a.made_in_session = self.sessions
                due.append((raised.id, a.by, a.note))
        return due

    def want(self, run_event_id: int, by: str, note: str) -> Optional[int]:
        """Remembers an acknowledgement of the run's RAISED event `run_event_id`; the current
        session's id to make it with now, or None while this session has not raised it yet."""
        episode = self._raised_by_run_id.get(run_event_id)
        if episode is None:
            raise HotfireError(grpc.StatusCode.NOT_FOUND, "event %d is no RAISED event of this run" % run_event_id)
        wanted = _Ack(episode, by, note, -1)
        self._acks.append(wanted)
        session_id = self._raised_in_session.get(episode)
        if session_id is not None:
            wanted.made_in_session = self.sessions
        return session_id


def _bytes_of(t: NDArray[np.int64], columns: Mapping[str, NDArray[np.float64]]) -> int:
    return 8 * len(t) * (1 + len(columns))


class KeptRun:
    """See the module's documentation. Made by Client.keep_run(); a context manager that
    close()s the run on a normal exit and stop()s it on an exception."""

    def __init__(self, client: Client, run_id: str, config: ConfigLike, *, servers: Sequence[str] = (),
                 max_bytes: int = 256 << 20, move_after_s: float = 30.0, max_moves: int = 10, bench: str = "",
                 description: str = "", operator_name: str = "", t0_ns: Optional[int] = None,
                 on_outputs: Optional[Callable[[pb.Outputs], None]] = None,
                 on_event: Optional[Callable[[AlarmEvent], None]] = None,
                 on_moved: Optional[Callable[[RunMove], None]] = None, collect: bool = True,
                 **streamer_options: Any) -> None:
        if not run_id:
            raise invalid_argument("run_id: must not be empty")
        if max_bytes < 1:
            raise invalid_argument("max_bytes: must be >= 1, got %d" % max_bytes)
        if not move_after_s > 0:
            raise invalid_argument("move_after_s: must be > 0, got %r" % move_after_s)
        if not 0 <= max_moves <= 100:
            raise invalid_argument("max_moves: must be in [0, 100], got %d" % max_moves)
        for name in ("collect", "on_event", "on_outputs", "give_up_after_s", "routing"):
            if name in streamer_options:
                raise invalid_argument("%s: set by the kept run itself" % name)
        self._clients = [client] + [client._sibling(s) for s in servers]
        self._run_id, self._config = run_id, config
        self._bench, self._description, self._operator_name, self._t0_ns = bench, description, operator_name, t0_ns
        self.max_bytes, self.move_after_s, self.max_moves = max_bytes, move_after_s, max_moves
        self._on_outputs, self._on_event, self._on_moved = on_outputs, on_event, on_moved
        self._streamer_options = streamer_options
        self._collect = collect

        self._lock = threading.Lock()
        self._ledger = AlarmLedger()
        self._history: List[Tuple[int, NDArray[np.int64], Dict[str, NDArray[np.float64]]]] = []
        self._armings: List[Tuple[int, str, bool]] = []  # (position, detector, armed)
        self.kept_bytes = 0
        self.keeping = True  # until stop_keeping()
        self.moves: List[RunMove] = []
        self._move_attempts = 0
        self._outputs_through = -1
        self._collector: Optional[OutputsCollector] = None
        self._events: List[AlarmEvent] = []
        self._late_acks: List[Tuple[int, str, str]] = []
        self._past_stats = StreamStats()
        self._streamer: Optional[Streamer] = None
        self._client = client
        self.session: Optional[Session] = None
        self.summary: Optional[RunSummary] = None

    # -- lifecycle ------------------------------------------------------------------------------

    def start(self) -> KeptRun:
        """Creates the run's first session on the client's server and starts its stream."""
        self.session = self._open(self._client)
        self._collector = OutputsCollector(self.session.info.detectors)
        self._start_streamer()
        return self

    def __enter__(self) -> KeptRun:
        return self

    def __exit__(self, exc_type: Optional[Type[BaseException]], exc: Optional[BaseException],
                 tb: Optional[TracebackType]) -> Literal[False]:
        if exc_type is None:
            self.close("closed by the Python client")
        else:
            self.stop()
        return False

    def send(self, t_ns: ArrayLike, columns: Mapping[str, ArrayLike]) -> int:
        """Streamer.send, keeping the batch; RESOURCE_EXHAUSTED (not sent) past max_bytes."""
        t = np.ascontiguousarray(t_ns, dtype=np.int64).reshape(-1)
        cols = {str(k): np.ascontiguousarray(v, dtype=np.float64).reshape(-1) for k, v in columns.items()}
        size = _bytes_of(t, cols)
        while True:
            streamer = self._current()
            if self.keeping and self.kept_bytes + size > self.max_bytes:
                raise HotfireError(grpc.StatusCode.RESOURCE_EXHAUSTED, (
                    "keep the run: the batch at sequence %d (%d samples) would take the samples kept since T0 to "
                    "%.1f MiB, over the limit of %.1f MiB (%d samples kept); it was not sent. Raise max_bytes for "
                    "runs this long, or stream without keeping the run")
                    % (streamer.next_sequence, len(t), (self.kept_bytes + size) / (1 << 20),
                       self.max_bytes / (1 << 20), sum(len(h[1]) for h in self._history)))
            try:
                sequence = streamer.send(t, cols)
            except HotfireError as error:
                self._move_or_raise(error)
                continue
            if self.keeping:
                self._history.append((sequence, t, cols))
                self.kept_bytes += size
            return sequence

    def stop_keeping(self) -> None:
        """Lets go of the kept samples and goes on as an unkept run: a lost session is raised, not
        moved. What a caller does when send() reports the limit and the firing must stay watched."""
        self.keeping = False
        self._history = []
        self._armings = []
        self.kept_bytes = 0

    def send_all(self, t_ns: ArrayLike, columns: Mapping[str, ArrayLike], batch_samples: int = 500) -> None:
        t = np.ascontiguousarray(t_ns, dtype=np.int64).reshape(-1)
        cols = {str(k): np.ascontiguousarray(v, dtype=np.float64).reshape(-1) for k, v in columns.items()}
        for begin in range(0, len(t), batch_samples):
            end = min(begin + batch_samples, len(t))
            self.send(t[begin:end], {k: v[begin:end] for k, v in cols.items()})

    def arm(self, detector: str, armed: bool) -> None:
        """Arms or disarms a detector from the next sample on (kept: a move arms it there too)."""
        streamer = self._current()
        if self.keeping:
            self._armings.append((streamer.next_sequence, detector, armed))
        try:
            streamer.arm(detector, armed)
        except HotfireError as error:
            self._move_or_raise(error)

    def acknowledge(self, event_id: int, by: str, note: str = "") -> None:
        """Acknowledges the run's RAISED event `event_id` (an id the callbacks were given). After
        a move that has not reached the episode yet, made once the new session raises it."""
        if not by:
            raise invalid_argument("by: must not be empty (who acknowledges the alarm)")
        with self._lock:
            session_id = self._ledger.want(event_id, by, note)
            streamer = self._streamer
        if session_id is None or streamer is None:
            return
        try:
            streamer.acknowledge(session_id, by, note)
        except HotfireError as error:
            self._move_or_raise(error)

    def finish(self) -> StreamResult:
        """Waits until every sample is processed (moving the run if its session is lost
        meanwhile); the run's result: outputs, events (run ids), stats summed over sessions."""
        while True:
            try:
                self._current().finish()
                self._apply_late_acks()
                return self.result()
            except HotfireError as error:
                self._move_or_raise(error)

    def close(self, reason: str = "") -> RunSummary:
        """finish(), then CloseSession (a session lost at the close moves the run and closes it
        there). The close's own events go to on_event and the result once; the summary is the
        last session's, which holds every sample, alarm and acknowledgement of the run."""
        while True:
            self.finish()
            session = self.session
            assert session is not None
            try:
                summary = self._retrying(functools.partial(session.close, reason))
            except HotfireError as error:
                self._move_or_raise(error)
                continue
            with self._lock:
                seen = self._ledger.last_session_event_id
            for event in summary.events:
                if event.id > seen:
                    self._event(event)
            self.summary = summary
            return summary

    def stop(self) -> None:
        if self._streamer is not None:
            self._streamer.stop()

    def result(self) -> StreamResult:
        with self._lock:
            outputs = self._collector.result() if self._collector is not None and self._collect else None
            return StreamResult(outputs, [], list(self._events), [], [], None, self.stats())

    def stats(self) -> StreamStats:
        """Summed over the run's sessions, but processed_through and unacked_samples: the current one's."""
        current = self._streamer.stats() if self._streamer is not None else StreamStats()
        for name in ("attaches", "reconnects", "batches_written", "batches_resent", "samples_rejected",
                     "duplicate_samples_dropped", "duplicate_events_dropped"):
            setattr(current, name, getattr(current, name) + getattr(self._past_stats, name))
        return current

    # -- internals ------------------------------------------------------------------------------

    def _current(self) -> Streamer:
        if self._streamer is None:
            raise failed_precondition("the kept run is not started: Client.keep_run() starts it")
        return self._streamer

    def _retrying(self, call: Callable[[], T]) -> T:
        """`call` (an idempotent unary call: CreateSession, CloseSession) tried again through
        UNAVAILABLE and DEADLINE_EXCEEDED for move_after_s, as the C++ client does."""
        deadline = time.monotonic() + self.move_after_s
        delay = 0.1
        while True:
            try:
                return call()
            except HotfireError as error:
                if error.code not in _TRANSIENT or time.monotonic() + delay > deadline:
                    raise
                time.sleep(delay)
                delay = min(2 * delay, 2.0)

    def _open(self, client: Client) -> Session:
        session = self._retrying(lambda: client.create_session(self._run_id, self._config, close_on_exit=False, bench=self._bench,
                                        description=self._description, operator_name=self._operator_name,
                                        t0_ns=self._t0_ns))
        if session.info.state != pb.SESSION_STATE_OPEN or session.info.next_sequence > 0:
            raise failed_precondition("run '%s' already has session %s (%s, %d samples streamed): a kept run starts "
                                      "a fresh session; use another run id" % (
                                          self._run_id, session.id, session.state, session.info.next_sequence))
        return session

    def _start_streamer(self) -> None:
        assert self.session is not None
        streamer = self.session.streamer(collect=False, on_outputs=self._outputs, on_event=self._event,
                                         give_up_after_s=self.move_after_s, **self._streamer_options)
        with self._lock:
            self._streamer = streamer

    def _should_move(self, error: HotfireError) -> bool:
        return self.keeping and (error.session_lost or error.code in _TRANSIENT)

    def _move_or_raise(self, error: HotfireError) -> None:
        while True:
            if not self._should_move(error):
                raise error
            if self._move_attempts >= self.max_moves:
                raise HotfireError(error.code, "%s (the run tried to move %d times, the most allowed: max_moves)"
                                   % (error.message, self._move_attempts), error.reason)
            try:
                self._move(error)
                return
            except HotfireError as again:
                error = again

    def _move(self, why: HotfireError) -> None:
        assert self.session is not None and self._streamer is not None
        self._streamer.stop()
        lost = self.session.id
        with self._lock:
            stats = self._streamer.stats()
            for name in ("attaches", "reconnects", "batches_written", "batches_resent", "samples_rejected",
                         "duplicate_samples_dropped", "duplicate_events_dropped"):
                setattr(self._past_stats, name, getattr(self._past_stats, name) + getattr(stats, name))
            self._streamer = None
            self._late_acks = []
        self._move_attempts += 1
        move = len(self.moves) + 1
        client = self._clients[self._move_attempts % len(self._clients)]
        self.session = self._open(client)
        with self._lock:
            self._ledger.begin_session()
        self._start_streamer()
        streamer = self._current()
        resent = 0
        armed = 0
        for sequence, t, cols in self._history:
            while armed < len(self._armings) and self._armings[armed][0] <= sequence:
                streamer.arm(self._armings[armed][1], self._armings[armed][2])
                armed += 1
            streamer.send(t, cols)
            resent += len(t)
        for _, detector, on in self._armings[armed:]:
            streamer.arm(detector, on)
        record = RunMove(move, why, lost, client.address, self.session.info, resent)
        self.moves.append(record)
        if self._on_moved is not None:
            self._on_moved(record)

    def _apply_late_acks(self) -> None:
        with self._lock:
            late, self._late_acks = self._late_acks, []
        assert self.session is not None
        for session_event_id, by, note in late:
            self.session.acknowledge(session_event_id, by, note)

    def _outputs(self, outputs: pb.Outputs) -> None:
        with self._lock:
            n = len(outputs.t_ns)
            last = outputs.first_sequence + n - 1
            if last <= self._outputs_through:
                return
            skip = self._outputs_through + 1 - outputs.first_sequence
            if skip > 0:
                _trim_outputs(outputs, skip)
            self._outputs_through = last
            if self._collect and self._collector is not None:
                self._collector.add(outputs)
        if self._on_outputs is not None:
            self._on_outputs(outputs)

    def _event(self, event: AlarmEvent) -> None:
        with self._lock:
            admitted = self._ledger.admit(event)
            due = self._ledger.take_acks_for(event)
            streamer = self._streamer
            if admitted is not None and self._collect:
                self._events.append(admitted)
        for session_event_id, by, note in due:
            try:
                if streamer is None:
                    raise failed_precondition("no stream")
                streamer.acknowledge(session_event_id, by, note)
            except HotfireError:  # the stream takes no more controls: made once it has finished
                with self._lock:
                    self._late_acks.append((session_event_id, by, note))
        if admitted is not None and self._on_event is not None:
            self._on_event(admitted)
