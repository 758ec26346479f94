#!/usr/bin/python3
"""How soon `hotfire stream` prints an alarm after the line that decides it is written to its
stdin, at a given line rate: the reference run's first alarm (p_out_cusum, decided by sample
37363) with the lines before 37000 written at once and the rest paced at --rate_hz.

    /usr/bin/python3 scripts/stream_latency.py --server 127.0.0.1:50051 --rate_hz 1000 [--batch_samples 50]

Needs a running hotfired and HOTFIRE_TOKEN (a writer's token); prints the latency in ms (docs/cli.md).
"""

import argparse
import os
import select
import subprocess
import sys
import time

SOURCE = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
DECIDING_SAMPLE = 37363  # the first RAISED event's decided_sequence on the reference run


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--server", required=True)
    parser.add_argument("--rate_hz", type=float, default=1000)
    parser.add_argument("--batch_samples", type=int, default=50)
    parser.add_argument("--max_delay_ms", type=int, default=20)
    parser.add_argument("--cli", default=os.path.join(SOURCE, "build", "clients", "cli", "hotfire"))
    args = parser.parse_args()
    with open(os.path.join(SOURCE, "tests", "data", "reference_run", "recording.csv"), "rb") as f:
        lines = f.read().splitlines(keepends=True)
    run_id = "latency_%d_%d" % (int(args.rate_hz), os.getpid())
    p = subprocess.Popen([args.cli, "stream", "--server", args.server, "--config",
                          os.path.join(SOURCE, "configs", "reference_run.json"), "--run_id", run_id,
                          "--batch_samples", str(args.batch_samples), "--max_delay_ms", str(args.max_delay_ms), "--quiet"],
                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, bufsize=0)
    p.stdin.write(b"".join(lines[:37001]))  # header + samples 0..36999
    written_at = None
    period = 1.0 / args.rate_hz
    start = time.monotonic()
    raised_at = None
    for i, sample in enumerate(range(37000, 37600)):
        # Until this line is due, watch stdout (so the alarm's time is not rounded to the period).
        due = start + i * period
        while raised_at is None:
            left = due - time.monotonic()
            if left <= 0:
                break
            ready, _, _ = select.select([p.stdout], [], [], left)
            if ready and b"RAISED" in p.stdout.readline():
                raised_at = time.monotonic()
        if raised_at is not None:
            break
        p.stdin.write(lines[sample + 1])
        if sample == DECIDING_SAMPLE:
            written_at = time.monotonic()
    while raised_at is None:
        ready, _, _ = select.select([p.stdout], [], [], 5)
        if not ready:
            sys.exit("no alarm within 5 s")
        if b"RAISED" in p.stdout.readline():
            raised_at = time.monotonic()
    p.stdin.close()
    p.wait()
    print("rate %g Hz, batch %d, max delay %d ms: alarm printed %.1f ms after its deciding line was written"
          % (args.rate_hz, args.batch_samples, args.max_delay_ms, 1000 * (raised_at - written_at)))


if __name__ == "__main__":
    main()
