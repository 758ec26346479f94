"""End-to-end tests of the C API (clients/capi/, hotfire/hotfire_c.h, docs/c-api.md): a C99
program (stream_recording.c) and Python's ctypes stream the reference run through
libhotfire_c.so.1 to a real hotfired on 127.0.0.1, and get `hotfire detect`'s outputs and episodes
on the same recording and configuration: every double equal with tolerance 0 (the C program
prints %.17g, which identifies a double exactly; ctypes reads the doubles themselves), NaN where
detect has nan; again through a proxy cutting the connection twice (the library resumes by
itself). Also: only the C symbols are exported, and bad calls get the status and the message the
header promises.

CMake passes, by environment: HOTFIRE_SOURCE_DIR, HOTFIRE_HOTFIRED_PATH, HOTFIRE_CLI_PATH,
HOTFIRE_C_LIBRARY (the .so), HOTFIRE_CAPI_PROGRAM (stream_recording), and PYTHONPATH with
tests/python_client (harness.py: the hotfired launcher, the tokens, detect's outputs read back;
cutting_proxy.py).
Run by /usr/bin/python3 (Debian's numpy).
"""

import ctypes
import os
import subprocess
import tempfile
import unittest

import numpy as np

import harness
from cutting_proxy import CuttingProxy

LIBRARY = os.environ.get("HOTFIRE_C_LIBRARY", os.path.join(harness.SOURCE, "build", "clients", "capi", "libhotfire_c.so.1"))
PROGRAM = os.environ.get("HOTFIRE_CAPI_PROGRAM", os.path.join(harness.SOURCE, "build", "tests", "capi_stream_recording"))

OK, INVALID_ARGUMENT, NOT_FOUND, RESOURCE_EXHAUSTED, FAILED_PRECONDITION, UNAVAILABLE = 0, 3, 5, 8, 9, 14
ROW_MAJOR, COLUMN_MAJOR = 0, 1
RAISED, CLEARED = 1, 2


class Output(ctypes.Structure):
    _fields_ = [("residual", ctypes.c_double), ("delta", ctypes.c_double), ("s1", ctypes.c_double),
                ("s2", ctypes.c_double), ("estimate", ctypes.c_double), ("nis", ctypes.c_double),
                ("covariance", ctypes.c_double), ("flags", ctypes.c_uint32), ("state", ctypes.c_int32),
                ("input_fault", ctypes.c_int32), ("reserved", ctypes.c_int32)]


class Event(ctypes.Structure):
    _fields_ = [("id", ctypes.c_uint64), ("episode_event_id", ctypes.c_uint64), ("kind", ctypes.c_int32),
                ("detector", ctypes.c_int32), ("direction", ctypes.c_int32), ("reserved", ctypes.c_int32),
                ("start_ns", ctypes.c_int64), ("end_ns", ctypes.c_int64), ("t_ns", ctypes.c_int64),
                ("detector_name", ctypes.c_char * 128), ("flag", ctypes.c_char * 128),
                ("reserved2", ctypes.c_int64 * 4)]


class Summary(ctypes.Structure):
    _fields_ = [(name, ctypes.c_int64) for name in (
        "samples_processed", "samples_rejected", "batches_processed", "batches_rejected", "alarms_raised",
        "alarms_acknowledged", "invalid_input_samples", "first_t_ns", "last_t_ns", "events", "events_dropped",
        "reconnects")] + [("reserved", ctypes.c_int64 * 4)]


def load_library():
    lib = ctypes.CDLL(LIBRARY)
    P, I32, I64, D = ctypes.c_void_p, ctypes.c_int32, ctypes.c_int64, ctypes.c_double
    signatures = {
        "hotfire_c_api_version": (I32, []),
        "hotfire_last_error": (ctypes.c_char_p, []),
        "hotfire_status_name": (ctypes.c_char_p, [I32]),
        "hotfire_state_name": (ctypes.c_char_p, [I32]),
        "hotfire_input_fault_name": (ctypes.c_char_p, [I32]),
        "hotfire_connect": (ctypes.c_int, [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, D, D, ctypes.POINTER(P)]),
        "hotfire_client_free": (None, [P]),
        "hotfire_session_open": (ctypes.c_int, [P, ctypes.c_char_p, ctypes.c_char_p, I32, ctypes.POINTER(P)]),
        "hotfire_session_open_kept": (ctypes.c_int, [P, ctypes.c_char_p, ctypes.c_char_p, I32, ctypes.c_char_p, D, D,
                                                     ctypes.POINTER(P)]),
        "hotfire_session_moves": (I32, [P]),
        "hotfire_session_id": (ctypes.c_char_p, [P]),
        "hotfire_session_channel_count": (I32, [P]),
        "hotfire_session_channel_name": (ctypes.c_char_p, [P, I32]),
        "hotfire_session_detector_count": (I32, [P]),
        "hotfire_session_detector_name": (ctypes.c_char_p, [P, I32]),
        "hotfire_session_flag_name": (ctypes.c_char_p, [P, I32, I32]),
        "hotfire_session_send": (ctypes.c_int, [P, P, I64, P, I32, I32, ctypes.POINTER(I64)]),
        "hotfire_session_read_outputs": (ctypes.c_int, [P, P, I64, P, I64, I32, ctypes.POINTER(I64), ctypes.POINTER(I64)]),
        "hotfire_session_read_events": (ctypes.c_int, [P, P, I64, I32, ctypes.POINTER(I64)]),
        "hotfire_session_close": (ctypes.c_int, [P, ctypes.c_char_p, ctypes.POINTER(Summary)]),
        "hotfire_session_free": (None, [P]),
    }
    for name, (restype, argtypes) in signatures.items():
        function = getattr(lib, name)
        function.restype = restype
        function.argtypes = argtypes
    return lib


def read_recording(path):
    """(header, time_ns int64 array, values float64 matrix) of a recording, read by numpy."""
    with open(path) as f:
        header = f.readline().strip().split(",")
    t_ns = np.loadtxt(path, delimiter=",", skiprows=1, usecols=0, dtype=np.int64)
    values = np.loadtxt(path, delimiter=",", skiprows=1, usecols=range(1, len(header)), dtype=np.float64)
    return header, t_ns, values


def same_numbers(a, b):
    """Equal float64 arrays with tolerance 0: the same bits, or NaN in both (detect writes any
    NaN as "nan", dropping its sign)."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    b = np.ascontiguousarray(b, dtype=np.float64)
    if a.shape != b.shape:
        return False
    both_nan = np.isnan(a) & np.isnan(b)
    return bool(np.all(both_nan | (a.view(np.uint64) == b.view(np.uint64))))


def episodes_from_events(events):
    """detect's episodes (detector, direction, flag, start_ns, end_ns) from CLEARED events,
    ordered as episodes.csv orders them (by start, then detector index, as printed)."""
    return sorted(events)


class CApiTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="hotfire_capi_")
        cls.server = harness.Hotfired(cls.dir)
        cls.token = harness.token("demo", "writer")
        cls.header, cls.table, cls.episodes = harness.offline()
        with open(harness.CONFIG) as f:
            cls.config = f.read()
        cls.lib = load_library()

    @classmethod
    def tearDownClass(cls):
        cls.server.stop()

    def expect_detects_outputs(self, header, table):
        self.assertEqual(header, self.header)
        for name in self.header:
            want, got = self.table[name], table[name]
            if want.dtype == np.float64:
                self.assertTrue(same_numbers(got, want), name)
            else:
                self.assertEqual(len(got), len(want), name)
                self.assertTrue(all(np.asarray(got) == want), name)

    def detects_episodes(self):
        return sorted((e[0], e[2], e[3], e[4]) for e in self.episodes)

    # --- the C program -------------------------------------------------------------------------

    def run_program(self, run_id, batch):
        outputs = os.path.join(self.dir, run_id + ".outputs.csv")
        events = os.path.join(self.dir, run_id + ".events.txt")
        r = subprocess.run([PROGRAM, self.server.address, harness.CONFIG, harness.RECORDING, run_id, str(batch),
                            outputs, events], env=dict(os.environ, HOTFIRE_TOKEN=self.token),
                           capture_output=True, text=True, timeout=600)
        self.assertEqual(r.returncode, 0, r.stderr + "\n" + self.server.log())
        return r.stdout, outputs, events

    def test_a_c_program_gets_detects_outputs_and_episodes(self):
        # 777: batches that do not divide the run, both layouts, a short last one (column-major).
        stdout, outputs, events = self.run_program("c_program", 777)
        header, table = harness.read_outputs_csv(outputs)
        self.expect_detects_outputs(header, table)
        self.assertIn("samples_processed 60000\n", stdout)
        self.assertIn("samples_rejected 0\n", stdout)
        self.assertIn("batches 78\n", stdout)  # ceil(60000 / 777)
        self.assertIn("events_dropped 0\n", stdout)
        cleared = []
        raised = 0
        with open(events) as f:
            for line in f:
                _, kind, detector, flag, start, end, _ = line.split()
                raised += kind == str(RAISED)
                if kind == str(CLEARED):
                    cleared.append((detector, flag, int(start), int(end)))
        self.assertEqual(sorted(cleared), self.detects_episodes())
        self.assertEqual(raised, len(self.episodes))
        self.assertIn("alarms_raised %d\n" % len(self.episodes), stdout)

    # --- ctypes -------------------------------------------------------------------------------

    def connect(self, target=None, give_up_s=0.0):
        client = ctypes.c_void_p()
        status = self.lib.hotfire_connect((target or self.server.address).encode(), self.token.encode(), None, 0.0,
                                          give_up_s, ctypes.byref(client))
        self.assertEqual(status, OK, self.lib.hotfire_last_error())
        return client

    def open_session(self, client, run_id, config=None, keep_outputs=1):
        session = ctypes.c_void_p()
        status = self.lib.hotfire_session_open(client, run_id.encode(), (config or self.config).encode(), keep_outputs,
                                               ctypes.byref(session))
        self.assertEqual(status, OK, self.lib.hotfire_last_error())
        return session

    def read_outputs(self, session, detectors, max_samples, timeout_ms):
        t_ns = np.zeros(max_samples, dtype=np.int64)
        outputs = (Output * (max_samples * detectors))()
        n, first = ctypes.c_int64(), ctypes.c_int64()
        status = self.lib.hotfire_session_read_outputs(session, t_ns.ctypes.data, max_samples, outputs,
                                                       max_samples * detectors, timeout_ms, ctypes.byref(n),
                                                       ctypes.byref(first))
        self.assertEqual(status, OK, self.lib.hotfire_last_error())
        return t_ns[:n.value], outputs[:n.value * detectors]

    def stream_with_ctypes(self, target, run_id, open_session=None, after_batch=None):
        """The reference run streamed through ctypes in batches of 1000, row-major and
        column-major in turn: (header, table) in detect's columns, the CLEARED events as
        (detector, flag, start_ns, end_ns), and the summary. `open_session(client)` opens the
        session (default: hotfire_session_open); `after_batch(i)` runs after the i-th send.
        self.moves is the session's hotfire_session_moves at the end."""
        lib = self.lib
        self.assertEqual(lib.hotfire_c_api_version() // 10000, 1)
        columns, t_ns, values = read_recording(harness.RECORDING)
        client = self.connect(target)
        session = open_session(client) if open_session else self.open_session(client, run_id)
        channels = [lib.hotfire_session_channel_name(session, c).decode()
                    for c in range(lib.hotfire_session_channel_count(session))]
        detectors = lib.hotfire_session_detector_count(session)
        matrix = np.ascontiguousarray(values[:, [columns.index(c) - 1 for c in channels]])  # session's order
        got_t, got = [], []
        batch = 1000
        for i, start in enumerate(range(0, len(t_ns), batch)):
            t = np.ascontiguousarray(t_ns[start:start + batch])
            # Row-major (numpy's C order) and column-major (its Fortran order) in turn.
            rows = matrix[start:start + batch]
            m = np.ascontiguousarray(rows) if i % 2 == 0 else np.asfortranarray(rows)
            first = ctypes.c_int64()
            status = lib.hotfire_session_send(session, t.ctypes.data, len(t), m.ctypes.data, len(channels),
                                              ROW_MAJOR if i % 2 == 0 else COLUMN_MAJOR, ctypes.byref(first))
            self.assertEqual(status, OK, lib.hotfire_last_error())
            self.assertEqual(first.value, start)
            t_read, o_read = self.read_outputs(session, detectors, 5000, 0)
            got_t.append(t_read)
            got.extend(o_read)
            if after_batch:
                after_batch(i)
        summary = Summary()
        self.assertEqual(lib.hotfire_session_close(session, b"ctypes test", ctypes.byref(summary)), OK,
                         lib.hotfire_last_error())
        while sum(len(t) for t in got_t) < len(t_ns):
            t_read, o_read = self.read_outputs(session, detectors, 5000, 5000)
            self.assertGreater(len(t_read), 0, "outputs missing after close")
            got_t.append(t_read)
            got.extend(o_read)
        events = (Event * 256)()
        n = ctypes.c_int64()
        self.assertEqual(lib.hotfire_session_read_events(session, events, 256, 0, ctypes.byref(n)), OK)
        self.assertEqual(summary.samples_processed, 60000)
        self.assertEqual(summary.events, n.value)
        self.assertEqual([e.id for e in events[:n.value]], list(range(1, n.value + 1)))  # each once, in order
        self.assertEqual(summary.first_t_ns, int(t_ns[0]))
        self.assertEqual(summary.last_t_ns, int(t_ns[-1]))

        # detect's table from what ctypes read: the same columns, by name.
        table = {"time_ns": np.concatenate(got_t)}
        header = ["time_ns"]
        for d in range(detectors):
            name = lib.hotfire_session_detector_name(session, d).decode()
            flags = [lib.hotfire_session_flag_name(session, d, w).decode() for w in (1, 2)]
            mine = got[d::detectors]
            for field in ("residual", "delta", "s1", "s2"):
                table["%s.%s" % (name, field)] = np.array([getattr(o, field) for o in mine])
            table["%s.%s" % (name, flags[0])] = np.array([o.flags & 1 for o in mine])
            table["%s.%s" % (name, flags[1])] = np.array([(o.flags >> 1) & 1 for o in mine])
            table["%s.state" % name] = np.array([lib.hotfire_state_name(o.state).decode() for o in mine], dtype=object)
            table["%s.input_fault" % name] = np.array([lib.hotfire_input_fault_name(o.input_fault).decode() for o in mine],
                                                      dtype=object)
            for field in ("estimate", "nis", "covariance"):
                table["%s.%s" % (name, field)] = np.array([getattr(o, field) for o in mine])
            table["%s.delta_at_floor" % name] = np.array([(o.flags >> 2) & 1 for o in mine])
            header += ["%s.%s" % (name, c) for c in ("residual", "delta", "s1", "s2", flags[0], flags[1], "state",
                                                     "input_fault", "estimate", "nis", "covariance", "delta_at_floor")]
        cleared = sorted((e.detector_name.decode(), e.flag.decode(), e.start_ns, e.end_ns)
                         for e in events[:n.value] if e.kind == CLEARED)
        self.moves = lib.hotfire_session_moves(session)
        lib.hotfire_session_free(session)
        lib.hotfire_client_free(client)
        return header, table, cleared, summary

    def test_ctypes_gets_detects_outputs_and_episodes(self):
        header, table, cleared, summary = self.stream_with_ctypes(None, "ctypes")
        self.expect_detects_outputs(header, table)
        self.assertEqual(cleared, self.detects_episodes())
        self.assertEqual(summary.reconnects, 0)

    def test_ctypes_gets_detects_outputs_through_a_connection_cut_twice(self):
        # The first connection (create, then the stream) is cut in the middle of the server's
        # 60th message, the reconnection's after the client's 12th: the library resumes by itself,
        # and the outputs are still detect's, each sample and event once.
        rules = [{"cut": {"side": "server", "message": 60, "at": "middle"}},
                 {"cut": {"side": "client", "message": 12, "at": "end"}}]
        proxy = CuttingProxy(self.server.port, rules)
        try:
            header, table, cleared, summary = self.stream_with_ctypes("127.0.0.1:%d" % proxy.port, "ctypes_cut")
        finally:
            proxy.close()
        self.assertEqual(proxy.cuts, 2)
        self.assertGreaterEqual(summary.reconnects, 2)
        self.expect_detects_outputs(header, table)
        self.assertEqual(cleared, self.detects_episodes())

    def open_kept(self, client, run_id, other_targets, keep_max_mb=64.0, move_after_s=1.0):
        session = ctypes.c_void_p()
        status = self.lib.hotfire_session_open_kept(client, run_id.encode(), self.config.encode(), 1,
                                                    other_targets.encode() if other_targets else None, keep_max_mb,
                                                    move_after_s, ctypes.byref(session))
        self.assertEqual(status, OK, self.lib.hotfire_last_error())
        return session

    def test_ctypes_keeps_a_run_whose_server_is_killed_and_gets_detects_outputs_once(self):
        # The run starts on a server of its own, which is killed (SIGKILL) after 30 of the 60
        # batches: the library moves the run to the class's server (re-created, the 30 000 kept
        # samples sent again), and what ctypes read is still detect's, each sample and event once.
        doomed = harness.Hotfired(tempfile.mkdtemp(dir=self.dir))
        def kill_midway(i):
            if i == 29:
                doomed.kill()
        try:
            header, table, cleared, summary = self.stream_with_ctypes(
                doomed.address, "ctypes_kept",
                open_session=lambda client: self.open_kept(client, "ctypes_kept", self.server.address),
                after_batch=kill_midway)
        finally:
            doomed.stop()
        self.assertEqual(self.moves, 1)
        self.expect_detects_outputs(header, table)
        self.assertEqual(cleared, self.detects_episodes())
        self.assertEqual(summary.samples_processed, 60000)  # the moved run's session holds them all

    def test_a_kept_run_refuses_a_batch_past_its_keep_limit_and_sends_nothing_of_it(self):
        client = self.connect()
        # The reference run's 5 channels and a time: 48 bytes a sample; 0.01 MiB holds 218 samples.
        session = self.open_kept(client, "ctypes_kept_small", None, keep_max_mb=0.01)
        n = self.lib.hotfire_session_channel_count(session)
        t = np.arange(1, 301, dtype=np.int64) * 1000000
        values = np.zeros((300, n))
        first = ctypes.c_int64()
        self.assertEqual(self.lib.hotfire_session_send(session, t.ctypes.data, 200, values.ctypes.data, n, ROW_MAJOR,
                                                       ctypes.byref(first)), OK, self.lib.hotfire_last_error())
        t2 = np.ascontiguousarray(t[200:])
        self.expect_error(self.lib.hotfire_session_send(session, t2.ctypes.data, 100, values.ctypes.data, n, ROW_MAJOR,
                                                        ctypes.byref(first)),
                          RESOURCE_EXHAUSTED, "keep the run: the batch at sequence 200 (100 samples)", "it was not sent")
        summary = Summary()
        self.assertEqual(self.lib.hotfire_session_close(session, b"limit", ctypes.byref(summary)), OK,
                         self.lib.hotfire_last_error())
        self.assertEqual(summary.samples_processed, 200)
        self.lib.hotfire_session_free(session)
        self.lib.hotfire_client_free(client)

    # --- the contract's edges ------------------------------------------------------------------

    def expect_error(self, status, code, *words):
        message = self.lib.hotfire_last_error().decode()
        self.assertEqual(status, code, message)
        for w in words:
            self.assertIn(w, message)

    def test_bad_calls_get_the_status_and_a_message_naming_what_is_wrong(self):
        lib = self.lib
        handle = ctypes.c_void_p()
        self.expect_error(lib.hotfire_connect(None, None, None, 0.0, 0.0, ctypes.byref(handle)), INVALID_ARGUMENT,
                          "target: must not be NULL")
        self.assertIsNone(handle.value)
        self.expect_error(lib.hotfire_connect(b"127.0.0.1:1", None, None, -1.0, 0.0, ctypes.byref(handle)),
                          INVALID_ARGUMENT, "call_timeout_s", "-1")
        self.expect_error(lib.hotfire_connect(b"127.0.0.1:1", None, b"/nonexistent/ca.pem", 0.0, 0.0,
                                              ctypes.byref(handle)), NOT_FOUND, "/nonexistent/ca.pem")
        self.expect_error(lib.hotfire_connect(b"x" * 5000, None, None, 0.0, 0.0, ctypes.byref(handle)),
                          INVALID_ARGUMENT, "target: longer than 4096 bytes")
        client = self.connect()
        # A configuration error names the field, as detect's does.
        bad = self.config.replace('"sample_rate_hz": 1000', '"sample_rate_hz": 1000, "bogus": 1')
        self.expect_error(lib.hotfire_session_open(client, b"bad_config", bad.encode(), 1, ctypes.byref(handle)),
                          INVALID_ARGUMENT, "config_json", "bogus")
        self.expect_error(lib.hotfire_session_open(client, b"k", self.config.encode(), 2, ctypes.byref(handle)),
                          INVALID_ARGUMENT, "keep_outputs")
        self.expect_error(lib.hotfire_session_open_kept(client, b"k", self.config.encode(), 1, None, 0.0, 1.0,
                                                        ctypes.byref(handle)),
                          INVALID_ARGUMENT, "keep_max_mb: must be in (0, 1048576] MiB, got 0")
        self.expect_error(lib.hotfire_session_open_kept(client, b"k", self.config.encode(), 1, None, 1.0, -1.0,
                                                        ctypes.byref(handle)),
                          INVALID_ARGUMENT, "move_after_s: must be in (0, 3600] s, got -1")

        session = self.open_session(client, "edges")
        t = np.array([0, 1000000], dtype=np.int64)
        v = np.zeros((2, 5))
        n = ctypes.c_int64()
        self.expect_error(lib.hotfire_session_send(session, None, 2, v.ctypes.data, 5, ROW_MAJOR, None),
                          INVALID_ARGUMENT, "t_ns: must not be NULL")
        self.expect_error(lib.hotfire_session_send(session, t.ctypes.data, 2, v.ctypes.data, 4, ROW_MAJOR, None),
                          INVALID_ARGUMENT, "n_channels: the session has 5 channels", "got 4")
        self.expect_error(lib.hotfire_session_send(session, t.ctypes.data, 0, v.ctypes.data, 5, ROW_MAJOR, None),
                          INVALID_ARGUMENT, "n_samples: must be in [1, 100000], got 0")
        self.expect_error(lib.hotfire_session_send(session, t.ctypes.data, 2, v.ctypes.data, 5, 7, None),
                          INVALID_ARGUMENT, "layout", "got 7")
        backwards = np.array([5, 5], dtype=np.int64)
        self.expect_error(lib.hotfire_session_send(session, backwards.ctypes.data, 2, v.ctypes.data, 5, ROW_MAJOR, None),
                          INVALID_ARGUMENT, "t_ns[1] = 5 is not after t_ns[0] = 5")
        outputs = (Output * 4)()
        self.expect_error(lib.hotfire_session_read_outputs(session, t.ctypes.data, 2, outputs, 4, 0, ctypes.byref(n),
                                                           None), INVALID_ARGUMENT, "outputs_capacity: 4 elements",
                          "2 samples of 4 detectors")
        self.expect_error(lib.hotfire_session_read_outputs(session, t.ctypes.data, 1, outputs, 4, -5, ctypes.byref(n),
                                                           None), INVALID_ARGUMENT, "timeout_ms")
        # Nothing sent: a read with a timeout comes back empty, not an error.
        self.assertEqual(lib.hotfire_session_read_outputs(session, t.ctypes.data, 1, outputs, 4, 50, ctypes.byref(n),
                                                          None), OK)
        self.assertEqual(n.value, 0)
        self.assertEqual(lib.hotfire_session_send(session, t.ctypes.data, 2, v.ctypes.data, 5, ROW_MAJOR, None), OK,
                         lib.hotfire_last_error())
        summary = Summary()
        self.assertEqual(lib.hotfire_session_close(session, None, ctypes.byref(summary)), OK, lib.hotfire_last_error())
        self.assertEqual(summary.samples_processed, 2)
        again = Summary()
        self.assertEqual(lib.hotfire_session_close(session, None, ctypes.byref(again)), OK)  # idempotent
        self.assertEqual(again.samples_processed, 2)
        self.expect_error(lib.hotfire_session_send(session, t.ctypes.data, 2, v.ctypes.data, 5, ROW_MAJOR, None),
                          FAILED_PRECONDITION, "after hotfire_session_close")
        lib.hotfire_session_free(session)
        # The run is closed: opening it again is refused with the session named.
        self.expect_error(lib.hotfire_session_open(client, b"edges", self.config.encode(), 1, ctypes.byref(handle)),
                          FAILED_PRECONDITION, "run 'edges' already has session", "closed")
        lib.hotfire_session_free(None)
        lib.hotfire_client_free(client)
        self.assertEqual(lib.hotfire_status_name(RESOURCE_EXHAUSTED), b"RESOURCE_EXHAUSTED")
        self.assertEqual(lib.hotfire_status_name(99), b"UNKNOWN_STATUS")

    def test_an_unreachable_server_is_unavailable_once_the_give_up_time_passes(self):
        lib = self.lib
        client = self.connect("127.0.0.1:1", give_up_s=0.5)
        handle = ctypes.c_void_p()
        self.expect_error(lib.hotfire_session_open(client, b"nowhere", self.config.encode(), 1, ctypes.byref(handle)),
                          UNAVAILABLE, "127.0.0.1:1")
        lib.hotfire_client_free(client)

    def test_the_library_exports_only_the_c_api(self):
        r = subprocess.run(["nm", "-D", "--defined-only", LIBRARY], capture_output=True, text=True, check=True)
        names = [line.split()[-1].split("@")[0] for line in r.stdout.splitlines() if line.strip()]
        functions = [n for n in names if n != "HOTFIRE_C_1"]
        self.assertIn("hotfire_session_send", functions)
        self.assertEqual([n for n in functions if not n.startswith("hotfire_")], [])
        soname = subprocess.run(["objdump", "-p", LIBRARY], capture_output=True, text=True, check=True).stdout
        self.assertIn("SONAME               libhotfire_c.so.1", soname)


if __name__ == "__main__":
    unittest.main()
