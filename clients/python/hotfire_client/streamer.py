"""Streamer: one session's StreamSamples stream, seen from the bench, resumed by itself.

send() numbers each batch and keeps it until an Acknowledgement covers it. When the stream breaks
(UNAVAILABLE, INTERNAL, DEADLINE_EXCEEDED, a CANCELLED or OK end not asked for), the streamer
reconnects after a capped exponential backoff (0.1 s doubling to 5 s, giving up after
give_up_after_s down) and attaches with what the caller has been given (DeliveryCursor: last
sample's outputs, last event id). The server answers Attached{next_sequence} and re-sends the
outputs and events the caller missed; the streamer re-sends its held batches from next_sequence
(trimming one the server processed in part) and the controls not yet answered. So every output
and every event reaches the callbacks exactly once, in order, and no sample is processed twice
or skipped. The same protocol and rules as the C++ client (clients/client/src/sample_streamer.cc,
docs/client.md "What survives a broken stream").

A stream ending with ABORTED (another client took the session over, or, with the session-lost
reason, the session died with its server instance: error.session_lost), NOT_FOUND,
FAILED_PRECONDITION (closed), OUT_OF_RANGE (what the caller lacks is no longer in the server's
replay buffer), UNAUTHENTICATED, PERMISSION_DENIED or INVALID_ARGUMENT stops the streamer: the
next send() or finish() raises it as a HotfireError.

Threads: a worker thread owns the stream (attach, reconnect loop, reading and dispatching the
responses: callbacks run there, one at a time, in stream order; they must not call send() or
finish()); gRPC's own thread pulls the requests from a generator that writes held batches and
controls in order, one write in flight. send() blocks while more than max_unacked_samples
samples would be held (a larger batch still goes, alone). All public methods are thread-safe.
"""

from __future__ import annotations

import random
import threading
import time
from types import TracebackType
from typing import (TYPE_CHECKING, Any, Callable, Dict, Iterator, List, Literal, Mapping, Optional, Sequence, Tuple,
                    Type)

import grpc
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._stubs import session_service_pb2 as pb
from .errors import SESSION_LOST, HotfireError, failed_precondition, invalid_argument, reason_of
from .events import AlarmEvent, Episode
from .outputs import OutputsCollector
from .resume import Batch, DeliveryCursor, UnackedBatches
from ._version import __version__

if TYPE_CHECKING:
    import pandas

    from .client import Client
    from .outputs import RunOutputs

_RETRYABLE = {grpc.StatusCode.OK, grpc.StatusCode.UNAVAILABLE, grpc.StatusCode.CANCELLED,
              grpc.StatusCode.INTERNAL, grpc.StatusCode.DEADLINE_EXCEEDED}
_OUTPUT_FIELDS = ("residual", "delta", "s1", "s2", "flags", "state", "input_fault", "estimate", "nis",
                  "covariance")
MODES = {"every_sample": pb.OUTPUT_MODE_EVERY_SAMPLE, "changes": pb.OUTPUT_MODE_CHANGES}


class StreamStats:
    """Counts of a streamer's life; read with Streamer.stats()."""

    def __init__(self) -> None:
        self.attaches = 0
        self.reconnects = 0
        self.batches_written = 0
        self.batches_resent = 0
        self.processed_through = -1
        self.samples_rejected = 0
        self.unacked_samples = 0
        self.duplicate_samples_dropped = 0
        self.duplicate_events_dropped = 0

    def __repr__(self) -> str:
        return "StreamStats(%s)" % ", ".join("%s=%r" % kv for kv in sorted(vars(self).items()))


class StreamResult:
    """What a finished stream delivered: outputs (RunOutputs; every_sample mode), changes
    (changes mode: hotfire.v1.DetectorChange list), events (AlarmEvent list, id order),
    rejections (hotfire.v1.BatchRejected list), control results, stats."""

    def __init__(self, outputs: Optional[RunOutputs], changes: List[pb.DetectorChange], events: List[AlarmEvent],
                 rejections: List[pb.BatchRejected], controls: List[pb.ControlResult], attached: Optional[pb.Attached],
                 stats: StreamStats) -> None:
        self.outputs = outputs
        self.changes = changes
        self.events = events
        self.rejections = rejections
        self.controls = controls
        self.attached = attached
        self.stats = stats

    @property
    def episodes(self) -> List[Episode]:
        from .events import episodes_from_events
        return episodes_from_events(self.events)

    def to_dataframe(self) -> pandas.DataFrame:
        if self.outputs is None:
            raise failed_precondition("no outputs: the stream ran in \"changes\" mode or with collect=False")
        return self.outputs.to_dataframe()


def _trim_outputs(outputs: pb.Outputs, count: int) -> None:
    del outputs.t_ns[:count]
    for series in outputs.detectors:
        for f in _OUTPUT_FIELDS:
            del getattr(series, f)[:count]
    outputs.first_sequence += count


class _Backoff:
    def __init__(self, initial_s: float, max_s: float, give_up_after_s: float) -> None:
        self.initial_s, self.max_s, self.give_up_after_s = initial_s, max_s, give_up_after_s
        self.reset()

    def reset(self) -> None:
        self._next = self.initial_s
        self._down_since: Optional[float] = None

    def next_delay(self) -> Optional[float]:
        now = time.monotonic()
        if self._down_since is None:
            self._down_since = now
        if now - self._down_since > self.give_up_after_s:
            return None
        delay = self._next * (0.8 + 0.4 * random.random())
        self._next = min(self._next * 2, self.max_s)
        return delay


class _Control:
    def __init__(self, request: pb.StreamRequest, position: int) -> None:
        self.request = request
        self.position = position  # written once the batches before this sequence are
        self.written = False


class Streamer:
    """See the module's documentation. Made by Session.streamer(); a context manager that
    finish()es on a normal exit and stop()s on an exception."""

    def __init__(self, client: Client, session_id: str, *, mode: str = "every_sample",
                 max_unacked_samples: Optional[int] = None, max_batch_samples: int = 0,
                 received_outputs_through: int = -1, received_event_id: int = 0,
                 client_name: str = "hotfire-python/" + __version__, give_up_after_s: float = 300.0,
                 finish_timeout_s: float = 30.0, backoff_initial_s: float = 0.1, backoff_max_s: float = 5.0,
                 on_attached: Optional[Callable[[pb.Attached], None]] = None,
                 on_outputs: Optional[Callable[[pb.Outputs], None]] = None,
                 on_changes: Optional[Callable[[List[pb.DetectorChange]], None]] = None,
                 on_event: Optional[Callable[[AlarmEvent], None]] = None,
                 on_disconnected: Optional[Callable[[HotfireError, float], None]] = None, collect: bool = True,
                 routing: Sequence[Tuple[str, str]] = ()) -> None:
        if mode not in MODES:
            raise invalid_argument("mode: %r is not one of %s" % (mode, ", ".join(MODES)))
        if max_unacked_samples is not None and max_unacked_samples < 1:
            raise invalid_argument("max_unacked_samples: must be >= 1, got %d" % max_unacked_samples)
        if max_batch_samples < 0:
            raise invalid_argument("max_batch_samples: must be >= 0, got %d" % max_batch_samples)
        for name, value in (("give_up_after_s", give_up_after_s), ("finish_timeout_s", finish_timeout_s),
                            ("backoff_initial_s", backoff_initial_s), ("backoff_max_s", backoff_max_s)):
            if not value > 0:
                raise invalid_argument("%s: must be > 0, got %r" % (name, value))
        self._client = client
        self._session_id = session_id
        self._routing = tuple(routing)  # x-hotfire-run-id / x-hotfire-instance (Session.routing)
        self._mode = mode
        self._max_unacked = max_unacked_samples
        self._max_batch = max_batch_samples
        self._client_name = client_name
        self._finish_timeout_s = finish_timeout_s
        self._on_attached, self._on_outputs, self._on_changes = on_attached, on_outputs, on_changes
        self._on_event, self._on_disconnected = on_event, on_disconnected
        self._collect = collect

        self._cond = threading.Condition()
        self._backoff = _Backoff(backoff_initial_s, backoff_max_s, give_up_after_s)
        self._unacked = UnackedBatches()
        self._cursor = DeliveryCursor(received_outputs_through, received_event_id)
        self._controls: List[_Control] = []
        self._channels: List[str] = []
        self._attached: Optional[pb.Attached] = None
        self._ever_attached = False
        self._write_cursor = 0
        self._resend_until = 0
        self._call: Any = None
        self._stream_id = 0          # which stream the request generator belongs to
        self._broken = True          # the current stream's reads have ended
        self._attach_done = False    # the current stream's Attached has been applied
        self._session_closed: Optional[str] = None  # Notice SESSION_CLOSED's message
        self._finish_requested = False
        self._stop_requested = False
        self._stopped = False
        self._fatal: Optional[HotfireError] = None
        self._terminal: Optional[HotfireError] = None  # HotfireError, or None for OK, once stopped
        self._stats = StreamStats()

        self._collector: Optional[OutputsCollector] = None
        self._changes: List[pb.DetectorChange] = []
        self._events: List[AlarmEvent] = []
        self._rejections: List[pb.BatchRejected] = []
        self._control_results: List[pb.ControlResult] = []
        self._worker = threading.Thread(target=self._run, name="hotfire-streamer", daemon=True)

    # -- lifecycle ------------------------------------------------------------------------------

    def start(self) -> Streamer:
        """Attaches (retrying while the server is unavailable); raises what stopped it.
        max_unacked_samples None: half the server's replay buffer (GetServerInfo), at most
        20 000, as `hotfire replay` does, so that what this client has not read yet when a
        connection dies is still held by the server when it resumes."""
        if self._max_unacked is None:
            buffer = self._client.server_info().limits.replay_buffer_samples
            self._max_unacked = min(20000, max(1, buffer // 2)) if buffer > 0 else 20000
        self._worker.start()
        with self._cond:
            self._cond.wait_for(lambda: self._ever_attached or self._stopped)
            failed = self._terminal
        if not self._ever_attached:
            self._worker.join()
            raise failed or self._error(grpc.StatusCode.INTERNAL, "the streamer stopped before attaching")
        return self

    def __enter__(self) -> Streamer:
        return self

    def __exit__(self, exc_type: Optional[Type[BaseException]], exc: Optional[BaseException],
                 tb: Optional[TracebackType]) -> Literal[False]:
        if exc_type is None:
            self.finish()
        else:
            self.stop()
        return False

    def finish(self) -> StreamResult:
        """Waits until every batch is acknowledged and every control answered (through
        reconnects), closes the write side and waits for the server to end the stream. Returns
        the StreamResult; raises why it stopped otherwise. Idempotent."""
        with self._cond:
            self._finish_requested = True
            self._cond.notify_all()
        self._worker.join()
        with self._cond:
            if self._terminal is not None:
                raise self._terminal
        return self.result()

    def stop(self) -> None:
        """Cancels the stream now; held batches are dropped. Idempotent."""
        with self._cond:
            if not self._stopped:
                self._stop_requested = True
                if self._call is not None:
                    self._call.cancel()
                self._cond.notify_all()
        if self._worker.is_alive():
            self._worker.join()

    def result(self) -> StreamResult:
        with self._cond:
            outputs = self._collector.result() if self._collector is not None else None
            return StreamResult(outputs, list(self._changes), list(self._events), list(self._rejections),
                                list(self._control_results), self._attached, self.stats())

    # -- what the caller sends ------------------------------------------------------------------

    def send(self, t_ns: ArrayLike, columns: Mapping[str, ArrayLike]) -> int:
        """Queues one batch: t_ns (int64 ns, increasing) and {channel: values} with every channel
        of the session, each as long as t_ns. Returns the sequence number of its first sample.
        Blocks while the unacknowledged samples would exceed the bound."""
        t = np.ascontiguousarray(t_ns, dtype=np.int64).reshape(-1)
        cols = {str(k): np.ascontiguousarray(v, dtype=np.float64).reshape(-1) for k, v in columns.items()}
        with self._cond:
            if not self._ever_attached:
                raise failed_precondition("send before start(): Session.streamer() gives a started Streamer")
            self._check_batch(t, cols)
            n = len(t)
            self._cond.wait_for(lambda: self._stopped or self._stop_requested or self._unacked.empty()
                                or self._unacked.samples + n <= (self._max_unacked or 0))
            if self._stopped:
                raise self._terminal or failed_precondition("the stream has finished")
            if self._stop_requested:
                raise HotfireError(grpc.StatusCode.CANCELLED, "the streamer was stopped")
            if self._finish_requested:
                raise failed_precondition("send after finish")
            sequence: int = self._unacked.push(Batch(0, t, {c: cols[c] for c in self._channels}))
            self._cond.notify_all()
            return sequence

    def send_all(self, t_ns: ArrayLike, columns: Mapping[str, ArrayLike], batch_samples: int = 500) -> Optional[int]:
        """Sends whole arrays in batches of batch_samples; returns the first sequence number."""
        if batch_samples < 1:
            raise invalid_argument("batch_samples: must be >= 1, got %d" % batch_samples)
        t = np.asarray(t_ns, dtype=np.int64)
        first: Optional[int] = None
        for start in range(0, len(t), batch_samples):
            end = start + batch_samples
            sequence = self.send(t[start:end], {k: np.asarray(v)[start:end] for k, v in columns.items()})
            first = sequence if first is None else first
        return first

    def arm(self, detector: str, armed: bool) -> None:
        """Arms or disarms a detector ("" for all) from the next sample on."""
        request = pb.StreamRequest(arm=pb.Arm(detector=detector, armed=armed))
        self._queue_control(request)

    def acknowledge(self, event_id: int, by: str, note: str = "") -> None:
        if not by:
            raise invalid_argument("by: must not be empty (who acknowledges the alarm)")
        request = pb.StreamRequest(acknowledge=pb.Acknowledge(event_id=event_id, by=by, note=note))
        self._queue_control(request)

    def stats(self) -> StreamStats:
        with self._cond:
            s = StreamStats()
            s.__dict__.update(vars(self._stats))
            s.unacked_samples = self._unacked.samples
            s.duplicate_samples_dropped = self._cursor.duplicate_samples
            s.duplicate_events_dropped = self._cursor.duplicate_events
            return s

    @property
    def attached(self) -> Optional[pb.Attached]:
        """The latest hotfire.v1.Attached."""
        with self._cond:
            return self._attached

    @property
    def next_sequence(self) -> int:
        with self._cond:
            return self._unacked.next_sequence

    # -- internals ------------------------------------------------------------------------------

    def _check_batch(self, t: NDArray[np.int64], cols: Dict[str, NDArray[np.float64]]) -> None:
        n = len(t)
        if n == 0:
            raise invalid_argument("batch: no samples (t_ns is empty)")
        if self._max_batch and n > self._max_batch:
            raise invalid_argument("batch: %d samples exceeds max_batch_samples %d" % (n, self._max_batch))
        for name, values in cols.items():
            if name not in self._channels:
                raise invalid_argument("batch: column '%s' is not a channel of the session (%s)"
                                       % (name, ", ".join(self._channels)))
            if len(values) != n:
                raise invalid_argument("batch: column '%s' has %d values for %d times" % (name, len(values), n))
        for name in self._channels:
            if name not in cols:
                raise invalid_argument("batch: no column for channel '%s'" % name)

    def _queue_control(self, request: pb.StreamRequest) -> None:
        with self._cond:
            if self._stopped:
                raise self._terminal or failed_precondition("the stream has finished")
            if self._stop_requested:
                raise HotfireError(grpc.StatusCode.CANCELLED, "the streamer was stopped")
            if self._finish_requested:
                raise failed_precondition("control after finish")
            self._controls.append(_Control(request, self._unacked.next_sequence))
            self._cond.notify_all()

    def _all_done(self) -> bool:
        return self._ever_attached and self._unacked.empty() and not self._controls

    def _error(self, code: grpc.StatusCode, message: str) -> HotfireError:
        return HotfireError(code, "session %s: %s" % (self._session_id, message))

    def _run(self) -> None:
        try:
            self._run_loop()
        except BaseException as e:  # a bug or a callback's exception: stop, never hang the caller
            with self._cond:
                self._terminal = self._error(grpc.StatusCode.INTERNAL, "the streamer failed: %r" % (e,))
                self._stopped = True
                self._cond.notify_all()
            raise

    def _run_loop(self) -> None:
        with self._cond:
            while True:
                self._cond.release()
                try:
                    code, details, reason = self._run_stream()
                finally:
                    self._cond.acquire()
                if self._fatal is not None:
                    self._terminal = self._fatal
                    break
                if self._stop_requested:
                    self._terminal = self._error(grpc.StatusCode.CANCELLED, "the streamer was stopped")
                    break
                if code == grpc.StatusCode.ABORTED and reason == SESSION_LOST:
                    # A lost session is nowhere to reconnect to: stop with it (error.session_lost).
                    self._terminal = HotfireError(code, "session %s: %s" % (self._session_id, details), reason)
                    break
                if code == grpc.StatusCode.ABORTED:
                    self._terminal = self._error(code, "the stream was taken over by another client (%s); "
                                                 "not reconnecting" % details)
                    break
                if self._finish_requested and self._all_done():
                    self._terminal = None
                    break
                if code == grpc.StatusCode.OK and self._session_closed is not None:
                    self._terminal = self._error(grpc.StatusCode.FAILED_PRECONDITION,
                                                 "closed while streaming (%s), %d samples not processed"
                                                 % (self._session_closed, self._unacked.samples))
                    break
                if code not in _RETRYABLE:
                    self._terminal = HotfireError(code, "session %s: %s" % (self._session_id, details), reason)
                    break
                delay = self._backoff.next_delay()
                if delay is None:
                    self._terminal = self._error(grpc.StatusCode.UNAVAILABLE,
                                                 "the stream has been down for more than %g s; last error: "
                                                 "%s: %s" % (self._backoff.give_up_after_s, code.name, details))
                    break
                self._stats.reconnects += 1
                if self._on_disconnected is not None:
                    self._cond.release()
                    try:
                        self._on_disconnected(HotfireError(code, details), delay)
                    finally:
                        self._cond.acquire()
                deadline = time.monotonic() + delay
                self._cond.wait_for(lambda: self._stop_requested, timeout=max(0.0, deadline - time.monotonic()))
            self._stopped = True
            self._cond.notify_all()

    def _run_stream(self) -> Tuple[grpc.StatusCode, str, str]:
        """One stream from attach to its end: (grpc.StatusCode, details, hotfire-reason)."""
        with self._cond:
            if self._stop_requested:
                return grpc.StatusCode.CANCELLED, "stopped", ""
            self._stream_id += 1
            stream_id = self._stream_id
            self._broken = False
            attach = pb.Attach(session_id=self._session_id, has_received_outputs=self._cursor.has_outputs,
                               received_outputs_through=self._cursor.outputs_through,
                               received_event_id=self._cursor.event_id, mode=MODES[self._mode],
                               client=self._client_name)
            self._attach_done = False
        call = self._client._stub.StreamSamples(self._requests(stream_id, pb.StreamRequest(attach=attach)),
                                                metadata=self._client._metadata + self._routing)
        with self._cond:
            self._call = call
            if self._stop_requested:
                call.cancel()
        timer = None
        try:
            first = next(call)
            with self._cond:
                if first.WhichOneof("message") != "attached":
                    self._fatal = self._error(grpc.StatusCode.INTERNAL, "the server answered the attach with %s "
                                              "instead of Attached" % first.WhichOneof("message"))
                    call.cancel()
                    return grpc.StatusCode.INTERNAL, "no Attached", ""
                self._apply_attached(first.attached)
                if self._fatal is not None:
                    call.cancel()
                    return grpc.StatusCode.INTERNAL, "attach refused by the client", ""
                self._cond.notify_all()
            if self._on_attached is not None:
                self._on_attached(first.attached)
            for response in call:
                self._dispatch(response, call)
                with self._cond:
                    if timer is None and self._finish_requested and self._all_done():
                        # Everything is acknowledged: the server should end the stream soon.
                        timer = threading.Timer(self._finish_timeout_s, call.cancel)
                        timer.daemon = True
                        timer.start()
            return grpc.StatusCode.OK, "", ""
        except grpc.RpcError as error:
            return error.code(), error.details() or "", reason_of(error)
        except Exception as error:  # a callback raised: end the stream and report it
            with self._cond:
                if self._fatal is None:
                    self._fatal = self._error(grpc.StatusCode.INTERNAL, "a callback raised %r" % (error,))
            call.cancel()
            return grpc.StatusCode.CANCELLED, "a callback raised", ""
        except StopIteration:
            return grpc.StatusCode.OK, "ended before Attached", ""
        finally:
            if timer is not None:
                timer.cancel()
            with self._cond:
                self._broken = True
                self._call = None
                self._cond.notify_all()

    def _apply_attached(self, attached: pb.Attached) -> None:
        nxt = attached.next_sequence
        if not self._ever_attached:
            self._channels = [c.name for c in attached.session.config.channels]
            self._collector = OutputsCollector(attached.session.detectors)
            self._unacked.rebase(nxt)
            self._ever_attached = True
        elif nxt < self._unacked.first_sequence:
            self._fatal = self._error(grpc.StatusCode.DATA_LOSS, "the server expects sequence %d but "
                                      "acknowledged samples up to %d before; not re-sending what this client "
                                      "no longer holds" % (nxt, self._unacked.first_sequence - 1))
            return
        else:
            try:
                self._unacked.resume(nxt)
            except ValueError as e:
                self._fatal = self._error(grpc.StatusCode.FAILED_PRECONDITION, str(e))
                return
        self._write_cursor = nxt
        self._resend_until = self._unacked.next_sequence
        for c in self._controls:
            c.written = False
        self._attached = attached
        self._stats.attaches += 1
        self._stats.processed_through = max(self._stats.processed_through, nxt - 1)
        self._backoff.reset()
        self._attach_done = True

    def _writer_can_proceed(self, stream_id: int) -> bool:
        if self._broken or self._stream_id != stream_id or self._stop_requested or self._fatal is not None:
            return True
        if not self._attach_done:
            return False
        if any(not c.written and c.position <= self._write_cursor for c in self._controls):
            return True
        if self._write_cursor < self._unacked.next_sequence and not self._unacked.empty():
            return True
        return self._finish_requested and self._all_done()

    def _requests(self, stream_id: int, attach_request: pb.StreamRequest) -> Iterator[pb.StreamRequest]:
        """The request iterator gRPC pulls from: the attach, then held batches and controls in
        order; returning ends the write side (WritesDone)."""
        yield attach_request
        while True:
            with self._cond:
                self._cond.wait_for(lambda: self._writer_can_proceed(stream_id))
                if (self._broken or self._stream_id != stream_id or self._stop_requested
                        or self._fatal is not None):
                    return
                request = None
                for c in self._controls:
                    if not c.written and c.position <= self._write_cursor:
                        c.written = True
                        request = c.request
                        break
                if request is None and self._write_cursor < self._unacked.next_sequence \
                        and not self._unacked.empty():
                    batch = self._unacked.batch_starting_at(self._write_cursor)
                    if batch is None:  # dropped by a consumed rejection: go on from the next one
                        self._write_cursor = self._unacked.next_held_from(self._write_cursor)
                        continue
                    request = pb.StreamRequest(batch=pb.SampleBatch(
                        first_sequence=batch.first_sequence, t_ns=batch.t_ns.tolist(),
                        columns=[pb.Column(channel=name, values=values.tolist())
                                 for name, values in batch.columns.items()]))
                    if self._write_cursor < self._resend_until and self._stats.attaches > 1:
                        self._stats.batches_resent += 1
                    self._stats.batches_written += 1
                    self._write_cursor += len(batch)
                if request is None:
                    return  # finish requested and everything done: close the write side
            yield request

    def _dispatch(self, response: pb.StreamResponse, call: Any) -> None:
        kind = response.WhichOneof("message")
        if kind == "outputs":
            outputs = response.outputs
            with self._cond:
                skip = self._cursor.admit_outputs(outputs.first_sequence, len(outputs.t_ns))
                if skip is None:
                    return
                if skip:
                    _trim_outputs(outputs, skip)
                if self._collect and self._collector is not None:
                    self._collector.add(outputs)
            if self._on_outputs is not None:
                self._on_outputs(outputs)
        elif kind == "changes":
            changes = response.changes
            with self._cond:
                first_new = self._cursor.admit_changes(changes.first_sequence, changes.last_sequence)
                if first_new is None:
                    return
                fresh = [c for c in changes.changes if c.sequence >= first_new]
                if self._collect:
                    self._changes.extend(fresh)
            if self._on_changes is not None:
                self._on_changes(fresh)
        elif kind == "event":
            with self._cond:
                if not self._cursor.admit_event(response.event.id):
                    return
                event = AlarmEvent.from_proto(response.event)
                self._events.append(event)
            if self._on_event is not None:
                self._on_event(event)
        elif kind == "ack":
            with self._cond:
                self._unacked.acknowledge(response.ack.processed_through)
                self._stats.processed_through = max(self._stats.processed_through, response.ack.processed_through)
                self._cond.notify_all()
        elif kind == "rejected":
            rejected = response.rejected
            with self._cond:
                self._rejections.append(rejected)
                if rejected.consumed:
                    self._stats.samples_rejected += self._unacked.drop_consumed(rejected.first_sequence,
                                                                                rejected.samples)
                elif rejected.reason == pb.BatchRejected.REASON_NOT_DURABLE:
                    # The server could not store it (its --data_dir is full or failing): nothing
                    # was lost, the batch stays unacknowledged. Resume after a backoff, which
                    # sends it again.
                    call.cancel()
                elif self._fatal is None:
                    self._fatal = self._error(
                        grpc.StatusCode.FAILED_PRECONDITION,
                        "the batch at sequence %d (%d samples) was rejected and not consumed (%s: %s); the "
                        "streamer cannot fix it" % (rejected.first_sequence, rejected.samples,
                                                    pb.BatchRejected.Reason.Name(rejected.reason), rejected.message))
                    call.cancel()
                self._cond.notify_all()
        elif kind == "control":
            with self._cond:
                for i, c in enumerate(self._controls):
                    if c.written:
                        del self._controls[i]
                        break
                self._control_results.append(response.control)
                self._cond.notify_all()
        elif kind == "notice":
            if response.notice.kind == pb.Notice.KIND_SESSION_CLOSED:
                with self._cond:
                    self._session_closed = response.notice.message
        elif kind == "attached":
            with self._cond:
                if self._fatal is None:
                    self._fatal = self._error(grpc.StatusCode.INTERNAL, "a second Attached on one stream")
                    call.cancel()
        # Anything else is a message of a newer server: ignored (the proto's compatibility rules).
