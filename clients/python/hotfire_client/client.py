"""Client: a connection to hotfired, its unary calls, and sessions as context managers.

    with Client("127.0.0.1:50051", token=TOKEN) as client:
        with client.create_session("run-42", "configs/reference_run.json") as session:
            result = session.stream(t_ns, {"p_in": p_in, ...})   # closes the session on exit
        df = result.to_dataframe()

Every call carries `authorization: Bearer <token>`. Plaintext unless `tls` is given
(TlsOptions: root certificates, optionally a client certificate and key, a server name override);
hotfired accepts a token over plaintext only from loopback. Unary calls have a deadline
(call_timeout_s); streams have none, and the channel pings an open stream every keepalive_s
(at least hotfired's --min_ping_interval_s, 5 s by default). Failed calls raise HotfireError with
the gRPC code and the server's message.

A Client (its grpc.Channel) is thread-safe and shared by any number of sessions and streamers.
"""

from __future__ import annotations

import dataclasses
import datetime
import os
from types import TracebackType
from typing import Any, Dict, Iterator, List, Literal, Mapping, Optional, Sequence, Tuple, Type, Union

import grpc
from numpy.typing import ArrayLike

from ._stubs import session_service_pb2 as pb
from ._stubs import session_service_pb2_grpc as pb_grpc
from .errors import HotfireError, invalid_argument

# Routing metadata (docs/scaling.md): the run a call concerns, which a proxy spreading runs over
# several hotfired instances hashes, and the instance holding its session once known.
RUN_ID_METADATA = "x-hotfire-run-id"
INSTANCE_METADATA = "x-hotfire-instance"
from .events import AlarmEvent, Episode, episodes_from_events
from .files import load_config
from .files import ConfigLike
from .streamer import StreamResult, Streamer
from .kept_run import KeptRun

# gRPC metadata pairs, such as Session.routing()'s.
Metadata = Sequence[Tuple[str, str]]

_STATES = {pb.SESSION_STATE_OPEN: "open", pb.SESSION_STATE_CLOSED: "closed",
           pb.SESSION_STATE_EXPIRED: "expired", pb.SESSION_STATE_ABANDONED: "abandoned"}


def _pem(value: Union[bytes, str, None], what: str) -> Optional[bytes]:
    if value is None:
        return None
    if isinstance(value, bytes):
        return value
    try:
        with open(value, "rb") as f:
            data = f.read()
    except OSError as e:
        raise HotfireError(grpc.StatusCode.NOT_FOUND, "%s: cannot read %s (%s)" % (what, value, e.strerror)) from None
    if not data:
        raise invalid_argument("%s: %s is empty" % (what, value))
    return data


@dataclasses.dataclass
class TlsOptions:
    """TLS to hotfired. Each PEM is bytes or a path to a file.
    root_certificates: the CA the server's certificate is checked against (None: the system's);
    certificate_chain + private_key: the client's certificate, for a server that verifies clients;
    server_name_override: the name checked in the server's certificate when it is not the
    address's host (tests, an address by IP)."""
    root_certificates: Union[bytes, str, None] = None
    certificate_chain: Union[bytes, str, None] = None
    private_key: Union[bytes, str, None] = None
    server_name_override: Optional[str] = None


@dataclasses.dataclass(frozen=True)
class DetectorInfo:
    name: str
    kind: str           # "signal", "passthrough", "rls", "ekf", "redline", "multivariate", "group"
    s1_flag: str        # physical name of flag_s1
    s2_flag: str
    residual_unit: str
    evidence: str = ""  # "fault_state" (flag lasts as long as the fault) or "change" (edges only)
    s1_meaning: str = ""  # the configuration's words for each flag, e.g. "leak upstream"
    s2_meaning: str = ""


@dataclasses.dataclass
class RunSummary:
    """CloseSession's answer: the session as closed and every event of the run (id order)."""
    session: pb.Session
    events: List[AlarmEvent]
    first_t_ns: int
    last_t_ns: int
    close_reason: str

    @property
    def episodes(self) -> List[Episode]:
        return episodes_from_events(self.events)

    @classmethod
    def from_proto(cls, summary: pb.RunSummary) -> RunSummary:
        return cls(summary.session, [AlarmEvent.from_proto(e) for e in summary.alarms], summary.first_t_ns,
                   summary.last_t_ns, summary.close_reason)


class Client:
    def __init__(self, address: str = "127.0.0.1:50051", token: Optional[str] = None, *,
                 tls: Optional[TlsOptions] = None, call_timeout_s: float = 10.0, keepalive_s: float = 10.0,
                 max_message_bytes: int = 64 << 20, channel_options: Sequence[Tuple[str, Any]] = ()) -> None:
        if not address:
            raise invalid_argument("address: must not be empty")
        if not call_timeout_s > 0:
            raise invalid_argument("call_timeout_s: must be > 0, got %r" % call_timeout_s)
        if not keepalive_s > 0:
            raise invalid_argument("keepalive_s: must be > 0, got %r" % keepalive_s)
        if token is None:
            token = os.environ.get("HOTFIRE_TOKEN")
        # What another server's Client needs to be this one's sibling (KeptRun's other servers).
        self._settings: Dict[str, Any] = dict(token=token, tls=tls, call_timeout_s=call_timeout_s,
                                              keepalive_s=keepalive_s, max_message_bytes=max_message_bytes,
                                              channel_options=channel_options)
        self.address = address
        self.call_timeout_s = call_timeout_s
        self._metadata: Tuple[Tuple[str, str], ...] = (("authorization", "Bearer " + token),) if token else ()
        options: List[Tuple[str, Any]] = [
            ("grpc.keepalive_time_ms", int(keepalive_s * 1000)),
            ("grpc.keepalive_timeout_ms", 10000),
            ("grpc.keepalive_permit_without_calls", 0),
            ("grpc.http2.max_pings_without_data", 0),
            ("grpc.initial_reconnect_backoff_ms", 100),
            ("grpc.max_reconnect_backoff_ms", 2000),
            ("grpc.max_receive_message_length", max_message_bytes),
            ("grpc.enable_retries", 0),
        ]
        if tls is None:
            self._channel = grpc.insecure_channel(address, options=options + list(channel_options))
        else:
            if (tls.certificate_chain is None) != (tls.private_key is None):
                raise invalid_argument("tls: give certificate_chain and private_key together, or neither")
            credentials = grpc.ssl_channel_credentials(
                root_certificates=_pem(tls.root_certificates, "tls.root_certificates"),
                private_key=_pem(tls.private_key, "tls.private_key"),
                certificate_chain=_pem(tls.certificate_chain, "tls.certificate_chain"))
            if tls.server_name_override:
                options.append(("grpc.ssl_target_name_override", tls.server_name_override))
            self._channel = grpc.secure_channel(address, credentials, options=options + list(channel_options))
        self._stub = pb_grpc.SessionServiceStub(self._channel)  # type: ignore[no-untyped-call]

    def close(self) -> None:
        self._channel.close()

    def _sibling(self, address: str) -> Client:
        """A Client of another server with this one's token, TLS and options."""
        return Client(address, **self._settings)

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc: object) -> Literal[False]:
        self.close()
        return False

    def _unary(self, method: str, request: Any, what: str, routing: Metadata = ()) -> Any:
        try:
            return getattr(self._stub, method)(request, timeout=self.call_timeout_s,
                                               metadata=self._metadata + tuple(routing))
        except grpc.RpcError as e:
            raise HotfireError.from_rpc_error(e, what) from None

    # -- sessions -------------------------------------------------------------------------------

    def server_info(self, *, routing: Metadata = ()) -> pb.ServerInfo:
        """hotfire.v1.ServerInfo: version, instance, the caller's tenant and role, the limits.
        Behind a proxy, `routing` (e.g. (("x-hotfire-run-id", run_id),)) says which instance
        answers: the one the run would be routed to."""
        return self._unary("GetServerInfo", pb.GetServerInfoRequest(), "GetServerInfo", routing)

    def create_session(self, run_id: Optional[str], config: ConfigLike, *, bench: str = "", description: str = "",
                       operator_name: str = "", t0_ns: Optional[int] = None,
                       t0_utc: Optional[datetime.datetime] = None, close_on_exit: bool = True,
                       operator: Optional[str] = None) -> Session:
        """Opens (or, same run_id and request, finds again) the session of a run. `config`: a
        RunConfig, a dict, JSON text or a path; the session's copy gets run_id as its run_id
        (the server wants them equal); run_id None takes the configuration's. The returned
        Session closes on leaving a `with` block unless close_on_exit is False (or
        session.keep_open() was called). `operator` is the old name of `operator_name`
        (RunRecord.operator_name), still accepted."""
        request = pb.CreateSessionRequest()
        request.config.CopyFrom(load_config(config))
        if run_id is None:
            run_id = request.config.run_id
        request.run_id = run_id
        request.config.run_id = run_id
        record = request.record
        if operator is not None:
            operator_name = operator_name or operator
        record.bench, record.description, record.operator_name = bench, description, operator_name
        if t0_ns is not None:
            record.t0_ns = int(t0_ns)
        if t0_utc is not None:
            record.t0_utc.FromDatetime(t0_utc.astimezone(datetime.timezone.utc).replace(tzinfo=None))
        # Behind a proxy routing by run (docs/scaling.md), the run id is the proxy's key.
        response = self._unary("CreateSession", request, "CreateSession run_id %s" % run_id,
                               routing=((RUN_ID_METADATA, run_id),))
        session = Session(self, response.session, close_on_exit=close_on_exit)
        session.created = response.created
        return session

    def keep_run(self, run_id: str, config: ConfigLike, *, servers: Sequence[str] = (), max_bytes: int = 256 << 20,
                 move_after_s: float = 30.0, max_moves: int = 10, **options: Any) -> KeptRun:
        """A started KeptRun: a new session for `run_id` streamed live, every sample kept since
        T0 (at most max_bytes, 8 bytes a time and a value) so that, when the session is lost with
        its server (or the server stays unreachable for move_after_s), the run moves to the next
        of `servers` (this client's address first, round again) and goes on, alarms delivered
        once, acknowledgements made again. Options: create_session's record fields (bench,
        description, operator_name, t0_ns), on_outputs, on_event, on_moved, collect, and
        Streamer's (mode, max_unacked_samples, ...). A context manager that closes the run."""
        return KeptRun(self, run_id, config, servers=servers, max_bytes=max_bytes, move_after_s=move_after_s,
                       max_moves=max_moves, **options).start()

    def get_session(self, session_id: str, *, close_on_exit: bool = False) -> Session:
        """The Session of an id (its own tenant's only); by default not closed on exit."""
        return Session(self, self._get(session_id), close_on_exit=close_on_exit)

    def _get(self, session_id: str, routing: Metadata = ()) -> pb.Session:
        return self._unary("GetSession", pb.GetSessionRequest(session_id=session_id), "GetSession %s" % session_id,
                           routing)

    def list_sessions(self, include_closed: bool = False, page_size: int = 0, *, archived: bool = False,
                      bench: str = "", state: Union[str, int, None] = None,
                      created_after: Optional[datetime.datetime] = None,
                      created_before: Optional[datetime.datetime] = None, limit: int = 0) -> List[pb.Session]:
        """The caller's tenant's sessions (all pages, or the first `limit`), newest first, as
        hotfire.v1.Session.

        archived: the run archive of a server with --data_dir (runs closed long ago) instead of
        the live sessions. bench, state (a SessionState value or name such as "CLOSED"),
        created_after and created_before (datetime, timezone-aware) filter either list.
        """
        request = pb.ListSessionsRequest(page_size=page_size, include_closed=include_closed, archived=archived,
                                         bench=bench)
        if state is not None:
            request.state = pb.SessionState.Value("SESSION_STATE_" + state.upper()) if isinstance(state, str) else state
        for field, when in (("created_after", created_after), ("created_before", created_before)):
            if when is not None:
                if when.tzinfo is None:
                    raise ValueError("%s: give a timezone-aware datetime (naive times are ambiguous)" % field)
                getattr(request, field).FromDatetime(when)
        sessions: List[pb.Session] = []
        while True:
            response = self._unary("ListSessions", request, "ListSessions")
            for session in response.sessions:
                if limit and len(sessions) >= limit:
                    return sessions
                sessions.append(session)
            request.page_token = response.next_page_token
            if not request.page_token or (limit and len(sessions) >= limit):
                return sessions

    def close_session(self, session_id: str, reason: str = "", *, routing: Metadata = ()) -> RunSummary:
        """Ends the run (open episodes end) and returns its RunSummary; again: the same summary."""
        response = self._unary("CloseSession", pb.CloseSessionRequest(session_id=session_id, reason=reason),
                               "CloseSession %s" % session_id, routing)
        return RunSummary.from_proto(response.summary)

    def export_session(self, session_id: str, *, routing: Metadata = ()) -> pb.RunExport:
        """hotfire.v1.RunExport: the post-test bundle (effective configuration, controls, alarms)."""
        return self._unary("ExportSession", pb.ExportSessionRequest(session_id=session_id),
                           "ExportSession %s" % session_id, routing)

    def acknowledge(self, session_id: str, event_id: int, by: str, note: str = "", *,
                    routing: Metadata = ()) -> AlarmEvent:
        """Acknowledges an alarm out of band (an operator's token); returns the ACKNOWLEDGED event."""
        if not by:
            raise invalid_argument("by: must not be empty (who acknowledges the alarm)")
        request = pb.AcknowledgeAlarmRequest(session_id=session_id,
                                             acknowledge=pb.Acknowledge(event_id=event_id, by=by, note=note))
        return AlarmEvent.from_proto(self._unary("AcknowledgeAlarm", request,
                                                 "AcknowledgeAlarm %s event %d" % (session_id, event_id),
                                                 routing))

    def watch(self, session_id: str, max_points_per_second: float = 2.0, history_s: float = 0.0,
              include_inputs: bool = False, *, routing: Metadata = ()) -> Watch:
        """A Watch of a live session (any role): iterate it for (kind, value) pairs."""
        return Watch(self, pb.WatchRequest(session_id=session_id, max_points_per_second=max_points_per_second,
                                           history_s=history_s, include_inputs=include_inputs), routing)


class Watch:
    """WatchSession as an iterator of (kind, value): ("session", hotfire.v1.Session),
    ("outputs", hotfire.v1.DecimatedOutputs), ("changes", hotfire.v1.DetectorChanges),
    ("event", AlarmEvent), ("notice", hotfire.v1.WatchNotice). Ends when the server ends the
    watch (the session closed, the watcher dropped) or on cancel(); a failed watch raises
    HotfireError. A context manager that cancels on exit."""

    def __init__(self, client: Client, request: pb.WatchRequest, routing: Metadata = ()) -> None:
        self._call = client._stub.WatchSession(request, metadata=client._metadata + tuple(routing))
        self._session_id = request.session_id

    def __iter__(self) -> Iterator[Tuple[str, Any]]:
        try:
            for response in self._call:
                kind = response.WhichOneof("message")
                if kind == "event":
                    yield kind, AlarmEvent.from_proto(response.event)
                elif kind is not None:
                    yield kind, getattr(response, kind)
        except grpc.RpcError as e:
            if e.code() == grpc.StatusCode.CANCELLED and self._call.cancelled():
                return
            raise HotfireError.from_rpc_error(e, "WatchSession %s" % self._session_id) from None

    def cancel(self) -> None:
        self._call.cancel()

    def __enter__(self) -> Watch:
        return self

    def __exit__(self, *exc: object) -> Literal[False]:
        self.cancel()
        return False


class Session:
    """One session of a run. `info` is the latest hotfire.v1.Session (refresh() asks again).
    As a context manager it closes the session on exit unless close_on_exit is False."""

    def __init__(self, client: Client, info: pb.Session, close_on_exit: bool = True) -> None:
        self.client = client
        self.info = info
        self.close_on_exit = close_on_exit
        self.created = False
        self.summary: Optional[RunSummary] = None

    @property
    def id(self) -> str:
        return self.info.session_id

    @property
    def run_id(self) -> str:
        return self.info.run_id

    @property
    def state(self) -> str:
        return _STATES.get(self.info.state, "unknown")

    @property
    def channels(self) -> List[str]:
        return [c.name for c in self.info.config.channels]

    @property
    def detectors(self) -> List[DetectorInfo]:
        return [DetectorInfo(d.name, d.kind, d.s1_flag, d.s2_flag, d.residual_unit, d.evidence, d.s1_meaning,
                             d.s2_meaning) for d in self.info.detectors]

    @property
    def instance(self) -> str:
        """The server instance holding the session (hotfired --instance_name)."""
        return self.info.instance

    def routing(self) -> Tuple[Tuple[str, str], ...]:
        """The routing metadata of this session's calls: its run id (a proxy's hash key) and,
        once known, its instance (docs/scaling.md)."""
        routing = [(RUN_ID_METADATA, self.info.run_id)] if self.info.run_id else []
        if self.info.instance:
            routing.append((INSTANCE_METADATA, self.info.instance))
        return tuple(routing)

    def refresh(self) -> Session:
        self.info = self.client._get(self.id, self.routing())
        return self

    def keep_open(self) -> Session:
        """Leaving the `with` block will not close the session."""
        self.close_on_exit = False
        return self

    def __enter__(self) -> Session:
        return self

    def __exit__(self, exc_type: Optional[Type[BaseException]], exc: Optional[BaseException],
                 tb: Optional[TracebackType]) -> Literal[False]:
        if self.close_on_exit and self.summary is None:
            self.close("closed by the Python client" if exc_type is None
                       else "closed by the Python client after %s" % exc_type.__name__)
        return False

    def close(self, reason: str = "") -> RunSummary:
        self.summary = self.client.close_session(self.id, reason, routing=self.routing())
        self.info = self.summary.session
        return self.summary

    def export(self) -> pb.RunExport:
        return self.client.export_session(self.id, routing=self.routing())

    def acknowledge(self, event_id: int, by: str, note: str = "") -> AlarmEvent:
        return self.client.acknowledge(self.id, event_id, by, note, routing=self.routing())

    def watch(self, max_points_per_second: float = 2.0, history_s: float = 0.0,
              include_inputs: bool = False) -> Watch:
        return self.client.watch(self.id, max_points_per_second, history_s, include_inputs, routing=self.routing())

    def streamer(self, **options: Any) -> Streamer:
        """A started Streamer on this session (Streamer's keyword options). A context manager:
        finish() on a normal exit, stop() on an exception."""
        options.setdefault("routing", self.routing())
        return Streamer(self.client, self.id, **options).start()

    def stream(self, t_ns: ArrayLike, columns: Mapping[str, ArrayLike], batch_samples: int = 500,
               **options: Any) -> StreamResult:
        """Streams whole arrays (t_ns and {channel: values}) in batches and returns the
        StreamResult once every sample is processed: outputs, events, stats."""
        with self.streamer(**options) as streamer:
            streamer.send_all(t_ns, columns, batch_samples)
        return streamer.result()
