"""ctest python_client.mypy: Debian's mypy on the Python client, with pyproject.toml's settings.

    type_check.py MYPY VENV_PYTHON PYPROJECT STAGE

1. The package as the wheel holds it (STAGE, the directory build_wheel.py built the wheel from):
   strict, no error.
2. A caller, type-checked against the package installed in the venv (found through its py.typed,
   as an IDE or a bench script's CI would): its correct uses pass, and each of its planted
   mistakes is reported on its line, and nothing else. Without py.typed or the hints, mypy
   would see an untyped module and report none of them.
Errors in installed packages are silenced by mypy, hence the package itself is checked in STAGE.
"""

import os
import subprocess
import sys
import tempfile

# Each planted mistake ends with "# error: CODE"; mypy must report CODE on that line.
CALLER = '''\
import datetime
from typing import Dict, List, Optional

import numpy as np
from numpy.typing import NDArray

import hotfire_client as hc


def correct(client: hc.Client) -> List[hc.Episode]:
    t_ns, columns = hc.read_recording("recording.csv")
    first: NDArray[np.int64] = t_ns
    series: Dict[str, NDArray[np.float64]] = columns
    with client.create_session("run-1", "config.json", t0_utc=datetime.datetime.now(datetime.timezone.utc)) as session:
        result: hc.StreamResult = session.stream(first, series, batch_samples=500)
    assert result.outputs is not None
    rls: hc.DetectorOutputs = result.outputs["rls_c"]
    flagged: NDArray[np.bool_] = rls.flag_s2
    summary: Optional[hc.RunSummary] = session.summary
    return summary.episodes if summary is not None and flagged.any() else []


def mistakes(client: hc.Client) -> None:
    hc.Client(50051)  # error: arg-type
    client.create_session("run-1", "config.json", close_on_exit="yes")  # error: arg-type
    seconds: str = hc.Episode("d", "s1", "f", 0, 1).duration_s  # error: assignment
    client.acknowledge("s-1", "7", by="operator")  # error: arg-type
    hc.__version__ + 1  # error: operator
'''


def main():
    mypy, venv_python, pyproject, stage = sys.argv[1:5]
    failures = []
    with tempfile.TemporaryDirectory(prefix="hotfire_mypy_") as work:
        common = [mypy, "--config-file", pyproject, "--cache-dir", os.path.join(work, "cache"),
                  "--show-error-codes", "--no-error-summary", "--no-color-output"]
        package = subprocess.run(common + ["-p", "hotfire_client"], cwd=stage, capture_output=True, text=True)
        print("package (%s): exit %d\n%s" % (stage, package.returncode, package.stdout + package.stderr))
        if package.returncode != 0 or package.stdout.strip():
            failures.append("the package does not type-check")

        caller = os.path.join(work, "caller.py")
        with open(caller, "w", encoding="utf-8") as f:
            f.write(CALLER)
        expected = set()
        for number, line in enumerate(CALLER.splitlines(), start=1):
            if "# error: " in line:
                expected.add((number, line.rsplit("# error: ", 1)[1].strip()))
        run = subprocess.run(common + ["--python-executable", venv_python, caller], cwd=work,
                             capture_output=True, text=True)
        print("caller against the venv's package: exit %d\n%s" % (run.returncode, run.stdout + run.stderr))
        reported = set()
        for line in run.stdout.splitlines():
            # caller.py:23: error: Argument 1 to "Client" has incompatible type "int"; ... [arg-type]
            parts = line.split(":", 3)
            if len(parts) == 4 and parts[0].endswith("caller.py") and parts[2].strip() == "error":
                code = parts[3].rsplit("[", 1)[1].rstrip("]") if parts[3].rstrip().endswith("]") else "?"
                reported.add((int(parts[1]), code))
        if reported != expected:
            failures.append("caller: expected errors %s, mypy reported %s (missing %s, unexpected %s)" % (
                sorted(expected), sorted(reported), sorted(expected - reported), sorted(reported - expected)))
    if failures:
        print("FAILED: " + "; ".join(failures))
        return 1
    print("OK: the package type-checks; the caller's %d planted mistakes were each reported" % len(expected))
    return 0


if __name__ == "__main__":
    sys.exit(main())
