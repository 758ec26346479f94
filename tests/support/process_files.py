"""Helpers the Python end-to-end tests share for the real processes they start.

Imported through PYTHONPATH=tests/support, which tests/CMakeLists.txt sets for the tests that use it.
"""

import os
import time


def wait_for_file(path, proc, seconds=60):
    """The stripped text of `path` once a process has written it (e.g. its --port_file), or None
    if `proc` exits first or `seconds` pass."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if os.path.exists(path):
            with open(path) as f:
                text = f.read().strip()
            if text:
                return text
        if proc.poll() is not None:
            return None
        time.sleep(0.1)
    return None
