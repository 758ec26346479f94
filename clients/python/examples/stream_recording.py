#!/usr/bin/env python3
"""Streams a recording to hotfired and draws paper-style figures from the outputs it returns.

    export HOTFIRE_TOKEN=...        # a writer token of a tenant
    venv/bin/python clients/python/examples/stream_recording.py \\
        --server 127.0.0.1:50051 --recording tests/data/reference_run/recording.csv \\
        --config configs/reference_run.json --labels tests/data/reference_run/labels.csv \\
        --out_dir out/python-figures

Writes, for each detector, residual_<d>.png (r(t) with its +-delta band, as the paper's
Fig. 4/7/10/12), cusum_<d>.png (S1, S2 of Eq. 7 against lambda*delta) and flags.png (the S1/S2
flags of every detector as lanes, with the stretches where a detector does not decide hatched:
no flag there is no "all clear"). Also writes the DataFrame (outputs.csv's columns) as
outputs_python.csv and prints the episodes. Time is seconds from the run's first sample.
"""

import argparse
import csv
import os
import sys

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import hotfire_client as hc  # noqa: E402


def not_monitoring_spans(x, monitoring):
    """[(x0, x1)] of the stretches where a detector is not monitoring."""
    spans, start = [], None
    for i, m in enumerate(monitoring):
        if not m and start is None:
            start = i
        elif m and start is not None:
            spans.append((x[start], x[i - 1]))
            start = None
    if start is not None:
        spans.append((x[start], x[-1]))
    return spans


def shade_labels(ax, labels, t0_ns):
    """Labelled intervals (labels.csv): faults red, commanded transients grey."""
    for label in labels:
        color = "tab:red" if label["kind"] == "fault" else "0.8"
        ax.axvspan((int(label["start_ns"]) - t0_ns) / 1e9, (int(label["end_ns"]) - t0_ns) / 1e9,
                   color=color, alpha=0.12, linewidth=0)


def shade(ax, x, detector):
    for x0, x1 in not_monitoring_spans(x, detector.monitoring):
        ax.axvspan(x0, x1, facecolor="none", edgecolor="0.6", hatch="//", linewidth=0)


def fit_ylim(ax, monitoring, *series):
    """Limits from the monitored samples: start-up and stop transients (not decided on) would
    otherwise flatten the part of the run that matters."""
    values = np.concatenate([np.asarray(s)[monitoring] for s in series]) if monitoring.any() else np.zeros(0)
    values = values[np.isfinite(values)]
    if values.size:
        lo, hi = values.min(), values.max()
        pad = 0.1 * (hi - lo) if hi > lo else max(abs(hi), 1.0) * 0.1
        ax.set_ylim(lo - pad, hi + pad)


def plot_run(outputs, episodes, lambdas, out_dir, labels=()):
    os.makedirs(out_dir, exist_ok=True)
    x = (outputs.t_ns - outputs.t_ns[0]) / 1e9
    written = []
    for name, d in outputs.detectors.items():
        fig, ax = plt.subplots(figsize=(10, 3.2))
        ax.plot(x, d.residual, lw=0.6, color="k", label="residual r(t)")
        ax.plot(x, d.delta, ":", lw=0.8, color="tab:red", label="+delta")
        ax.plot(x, -d.delta, ":", lw=0.8, color="tab:red", label="-delta")
        shade(ax, x, d)
        shade_labels(ax, labels, outputs.t_ns[0])
        fit_ylim(ax, d.monitoring, d.residual, d.delta, -d.delta)
        ax.set_xlabel("time since the first sample (s)")
        ax.set_ylabel("%s (%s)" % (name, d.residual_unit or "1"))
        ax.set_title("%s: residual and its threshold band" % name)
        ax.legend(loc="upper right", fontsize=8)
        fig.tight_layout()
        path = os.path.join(out_dir, "residual_%s.png" % name)
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)

        if name in lambdas:
            fig, ax = plt.subplots(figsize=(10, 3.2))
            ax.plot(x, d.s1, lw=0.7, color="tab:blue", label="S1")
            ax.plot(x, d.s2, lw=0.7, color="tab:orange", label="S2")
            ax.plot(x, lambdas[name] * d.delta, "--", lw=0.8, color="tab:red", label="threshold_factor * delta")
            shade(ax, x, d)
            fit_ylim(ax, d.monitoring, d.s1, d.s2, lambdas[name] * d.delta)
            ax.set_xlabel("time since the first sample (s)")
            ax.set_ylabel("CUSUM (%s)" % (d.residual_unit or "1"))
            ax.set_title("%s: CUSUM sums of Eq. (7)" % name)
            ax.legend(loc="upper right", fontsize=8)
            fig.tight_layout()
            path = os.path.join(out_dir, "cusum_%s.png" % name)
            fig.savefig(path, dpi=110)
            plt.close(fig)
            written.append(path)

    names = list(outputs.detectors)
    fig, axes = plt.subplots(len(names), 1, figsize=(10, 1.3 * len(names) + 0.8), sharex=True, squeeze=False)
    for ax, name in zip(axes[:, 0], names):
        d = outputs.detectors[name]
        ax.fill_between(x, 0, d.flag_s1.astype(float), step="mid", color="tab:blue", alpha=0.8,
                        label=d.s1_flag)
        ax.fill_between(x, 0, -d.flag_s2.astype(float), step="mid", color="tab:orange", alpha=0.8,
                        label=d.s2_flag)
        shade(ax, x, d)
        shade_labels(ax, labels, outputs.t_ns[0])
        for e in episodes:
            if e.detector == name:
                ax.axvline((e.start_ns - outputs.t_ns[0]) / 1e9, color="tab:red", lw=0.6)
        ax.set_ylim(-1.2, 1.2)
        ax.set_yticks([-1, 0, 1])
        ax.set_ylabel(name, rotation=0, ha="right", fontsize=8)
        ax.legend(loc="upper right", fontsize=7)
    axes[-1, 0].set_xlabel("time since the first sample (s); hatched: not monitoring")
    fig.suptitle("flags (S1 up, S2 down), alarm starts in red")
    fig.tight_layout()
    path = os.path.join(out_dir, "flags.png")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)
    return written


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--server", default="127.0.0.1:50051")
    p.add_argument("--token", default=None, help="default: $HOTFIRE_TOKEN")
    p.add_argument("--tls_ca", default=None, help="PEM CA: connect with TLS")
    p.add_argument("--recording", required=True)
    p.add_argument("--config", required=True)
    p.add_argument("--labels", default=None, help="labels.csv: labelled intervals shaded")
    p.add_argument("--run_id", default=None, help="default: the configuration's run_id + '-python'")
    p.add_argument("--batch_samples", type=int, default=500)
    p.add_argument("--out_dir", default="out/python-figures")
    args = p.parse_args(argv)

    config = hc.load_config(args.config)
    t_ns, columns = hc.read_recording(args.recording)
    tls = hc.TlsOptions(root_certificates=args.tls_ca) if args.tls_ca else None
    run_id = args.run_id or (config.run_id or "run") + "-python"
    with hc.Client(args.server, args.token, tls=tls) as client:
        with client.create_session(run_id, config) as session:
            result = session.stream(t_ns, columns, batch_samples=args.batch_samples,
                                    on_event=lambda e: print("[%8.3f s] %-12s %s %s (%s)  event %d" % (
                                        (e.decided_ns - t_ns[0]) / 1e9, e.kind.upper(), e.detector_name,
                                        e.flag, e.direction, e.id)))
        episodes = session.summary.episodes
    # The CUSUM's threshold factor (λ of Eq. 7): flags when S > threshold_factor * delta. Default 2.
    lambdas = {d.name: d.cusum.threshold_factor if d.cusum.HasField("threshold_factor") else 2.0
               for d in config.detectors if d.WhichOneof("kind") != "redline"}
    os.makedirs(args.out_dir, exist_ok=True)
    result.to_dataframe().to_csv(os.path.join(args.out_dir, "outputs_python.csv"), index=False)
    labels = []
    if args.labels:
        with open(args.labels, newline="") as f:
            labels = list(csv.DictReader(f))
    for path in plot_run(result.outputs, episodes, lambdas, args.out_dir, labels):
        print(path)
    print("%d samples, %d episodes:" % (len(result.outputs), len(episodes)))
    for e in episodes:
        print("  %-14s %s %-22s %8.3f - %8.3f s" % (e.detector, e.direction, e.flag,
                                                    (e.start_ns - t_ns[0]) / 1e9, (e.end_ns - t_ns[0]) / 1e9))
    return 0


if __name__ == "__main__":
    sys.exit(main())
