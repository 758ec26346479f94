#!/usr/bin/env python3
"""Runs two detector configurations on the same recording through hotfired and compares them:
per detector, the samples flagged, the episodes (start, end, duration) and, with --labels, how
long after each labelled fault's start the first alarm came.

    venv/bin/python clients/python/examples/compare_configs.py \\
        --recording tests/data/reference_run/recording.csv --labels tests/data/reference_run/labels.csv \\
        configs/paper/rls_std_tdet3.json configs/paper/rls_max_theta10.json

Each configuration is a separate session (run id: the configuration's file name); the outputs
come back as DataFrames, so the comparison is a few lines of pandas.
"""

import argparse
import csv
import os
import sys

import hotfire_client as hc  # noqa: E402


def read_labels(path):
    with open(path, newline="") as f:
        return [r for r in csv.DictReader(f)]


def run(client, recording, config_path, batch_samples):
    config = hc.load_config(config_path)
    run_id = os.path.splitext(os.path.basename(config_path))[0] + "-compare"
    t_ns, columns = recording
    with client.create_session(run_id, config) as session:
        result = session.stream(t_ns, columns, batch_samples=batch_samples)
    return result.to_dataframe(), session.summary.episodes


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--server", default="127.0.0.1:50051")
    p.add_argument("--token", default=None, help="default: $HOTFIRE_TOKEN")
    p.add_argument("--recording", required=True)
    p.add_argument("--labels", default=None)
    p.add_argument("--batch_samples", type=int, default=1000)
    p.add_argument("configs", nargs=2)
    args = p.parse_args(argv)

    recording = hc.read_recording(args.recording)
    t0 = int(recording[0][0])
    faults = [r for r in read_labels(args.labels) if r["kind"] == "fault"] if args.labels else []
    with hc.Client(args.server, args.token) as client:
        for path in args.configs:
            df, episodes = run(client, recording, path, args.batch_samples)
            print("== %s" % path)
            detectors = sorted({c.split(".")[0] for c in df.columns if c != "time_ns"},
                               key=lambda n: list(df.columns).index(n + ".residual"))
            for name in detectors:
                flag_cols = [c for c in df.columns if c.startswith(name + ".")][4:6]
                flagged = int((df[flag_cols[0]] | df[flag_cols[1]]).sum())
                monitoring = float((df[name + ".state"] == "monitoring").mean())
                mine = [e for e in episodes if e.detector == name]
                print("  %-16s flagged %6d samples, monitoring %5.1f %% of the run, %d episodes"
                      % (name, flagged, 100 * monitoring, len(mine)))
                for e in mine:
                    print("      %s %-24s %8.3f - %8.3f s (%.3f s)" % (
                        e.direction, e.flag, (e.start_ns - t0) / 1e9, (e.end_ns - t0) / 1e9, e.duration_s))
                for label in faults:
                    start, end = int(label["start_ns"]), int(label["end_ns"])
                    hits = [e for e in mine if e.end_ns >= start and e.start_ns <= end]
                    if hits:
                        print("      %s: first alarm %.3f s after its start"
                              % (label["name"], (min(e.start_ns for e in hits) - start) / 1e9))
                    else:
                        print("      %s: not detected" % label["name"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
