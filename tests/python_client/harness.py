"""What the Python client's tests share: a real hotfired on 127.0.0.1 (an ephemeral port, the
example tenants of deploy/), the example tokens, and the offline truth (`hotfire detect` on the
reference run, its outputs.csv and episodes.csv read back exactly).

CMake passes, by environment: HOTFIRE_SOURCE_DIR, HOTFIRE_HOTFIRED_PATH, HOTFIRE_CLI_PATH,
HOTFIRE_PYTHON_WHEEL and HOTFIRE_PROJECT_VERSION. The tests run under the interpreter of a virtual
environment the wheel is installed in (tests/python_client/install_wheel.sh): hotfire_client is
the installed package, never the source tree (test_wheel.py checks which one was imported).
"""

import csv
import ctypes
import os
import signal
import subprocess
import tempfile
import time

SOURCE = os.environ.get("HOTFIRE_SOURCE_DIR") or os.path.normpath(
    os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))

import numpy as np  # noqa: E402

HOTFIRED = os.environ.get("HOTFIRE_HOTFIRED_PATH", os.path.join(SOURCE, "build", "server", "hotfired"))
CLI = os.environ.get("HOTFIRE_CLI_PATH", os.path.join(SOURCE, "build", "clients", "cli", "hotfire"))
RECORDING = os.path.join(SOURCE, "tests", "data", "reference_run", "recording.csv")
LABELS = os.path.join(SOURCE, "tests", "data", "reference_run", "labels.csv")
CONFIG = os.path.join(SOURCE, "configs", "reference_run.json")
TENANTS = os.path.join(SOURCE, "deploy", "tenants.example.json")
TOKENS = os.path.join(SOURCE, "deploy", "tenants.example.tokens.txt")
SCENARIOS = os.path.join(SOURCE, "tests", "data", "resume_scenarios.json")


def token(tenant, role):
    with open(TOKENS) as f:
        for line in f:
            parts = line.split()
            if len(parts) == 3 and parts[0] == tenant and parts[1] == role:
                return parts[2]
    raise KeyError("no %s %s token in %s" % (tenant, role, TOKENS))


def _die_with_parent():
    """In the child before exec: SIGTERM when the test process dies (a ctest timeout kills the
    test, not its server), so that no hotfired outlives its test."""
    ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


class Hotfired:
    """hotfired as a child process; stop() ends it (SIGTERM, then SIGKILL)."""

    def __init__(self, directory, extra_args=()):
        port_file = os.path.join(directory, "hotfired.port")
        self.log_path = os.path.join(directory, "hotfired.log")
        self._log = open(self.log_path, "wb")
        self._process = subprocess.Popen(
            [HOTFIRED, "--listen=127.0.0.1:0", "--metrics_listen=127.0.0.1:0", "--port_file=" + port_file, "--tenants=" + TENANTS,
             "--drain_timeout_s=1", *extra_args], stdout=self._log, stderr=subprocess.STDOUT,
            preexec_fn=_die_with_parent)
        self.port = 0
        for _ in range(600):  # up to 60 s: sanitizer builds start slowly
            if self._process.poll() is not None:
                break
            try:
                with open(port_file) as f:
                    self.port = int(f.read().strip() or 0)
            except (OSError, ValueError):
                pass
            if self.port:
                break
            time.sleep(0.1)
        if not self.port:
            self.stop()
            raise RuntimeError("hotfired did not start: " + self.log())

    @property
    def address(self):
        return "127.0.0.1:%d" % self.port

    def log(self):
        with open(self.log_path, "rb") as f:
            return f.read().decode("utf-8", "replace")[-4000:]

    def kill(self):
        """Ends it at once, as a crash would (SIGKILL: no drain, its sessions gone)."""
        if self._process.poll() is None:
            self._process.kill()
            self._process.wait()
        self._log.close()

    def stop(self):
        if self._process.poll() is None:
            self._process.terminate()
            try:
                self._process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self._process.kill()
                self._process.wait()
        self._log.close()


DOUBLE_COLUMNS = ("residual", "delta", "s1", "s2", "estimate", "nis", "covariance")


def read_outputs_csv(path):
    """outputs.csv as {column: array}: doubles parsed with float() (exact for its shortest
    round-trip form), time_ns and 0/1 flags as int64, state and input_fault as strings."""
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        rows = list(reader)
    table = {}
    for j, name in enumerate(header):
        cells = [r[j] for r in rows]
        if name == "time_ns":
            table[name] = np.array([int(c) for c in cells], dtype=np.int64)
        elif name.endswith(".state") or name.endswith(".input_fault"):
            table[name] = np.array(cells, dtype=object)
        elif name.rsplit(".", 1)[-1] in DOUBLE_COLUMNS:
            table[name] = np.array([float(c) for c in cells], dtype=np.float64)
        else:  # the two flags and delta_at_floor, 0/1
            table[name] = np.array([int(c) for c in cells], dtype=np.int64)
    return header, table


def read_episodes_csv(path):
    with open(path, newline="") as f:
        reader = csv.reader(f)
        next(reader)
        return [(r[0], r[1], r[2], int(r[3]), int(r[4])) for r in reader if r]


_OFFLINE = {}


def offline(config=CONFIG):
    """(header, table, episodes) of `hotfire detect` on the reference run with `config`."""
    if config not in _OFFLINE:
        out = tempfile.mkdtemp(prefix="hotfire_pyclient_detect_")
        subprocess.run([CLI, "detect", "--recording", RECORDING, "--config", config, "--out_dir", out],
                       check=True, stdout=subprocess.DEVNULL)
        header, table = read_outputs_csv(os.path.join(out, "outputs.csv"))
        _OFFLINE[config] = (header, table, read_episodes_csv(os.path.join(out, "episodes.csv")))
    return _OFFLINE[config]


def same_bits(a, b):
    """Equal arrays of float64, bit for bit (so NaN equals NaN, and -0 differs from 0)."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    b = np.ascontiguousarray(b, dtype=np.float64)
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))


def dataframe_mismatches(df, header, table):
    """The columns of `df` that differ from detect's table (names, order, values): [] if none."""
    problems = []
    if list(df.columns) != header:
        problems.append("columns %s != %s" % (list(df.columns)[:14], header[:14]))
        return problems
    for name in header:
        got, want = df[name].to_numpy(), table[name]
        if want.dtype == np.float64:
            ok = same_bits(got, want)
        else:
            ok = len(got) == len(want) and all(np.asarray(got) == want)
        if not ok:
            problems.append(name)
    return problems
