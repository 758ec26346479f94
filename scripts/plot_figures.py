#!/usr/bin/python3
"""Figures of a Hotfire run, in the style of the paper's: signals, residuals, flags, CUSUM sums.

Reads what `hotfire simulate` and `hotfire detect` write (recording.csv, labels.csv, outputs.csv,
episodes.csv; see hotfire_csv.py) and writes PNGs:

  signals.png              the recording (paper Fig. 1-3): pressures in bar and mass flows in kg/s,
                           each group on its own axis, any other channel raw on its own axis
  residual_<detector>.png  r(t) with the +delta/-delta band dotted (Fig. 4, 7, 10, 12)
  flags_<detector>.png     the S1 and S2 flags as 0/1 lanes (Fig. 5, 6, 8, 9, 11, 13)
  cusum_<detector>.png     S1 and S2 of Eq. (7), with the decision threshold lambda*delta
  flags_overview.png       (--summary) one lane per detector, to compare configurations

With --config RUN.json (the run configuration the outputs came from) everything a figure can take
from the configuration comes from it: lambda of each detector (cusum.threshold_factor, or the
default 2; a lambda the engine derives from target_false_alarms_per_hour is not in the file and is
said so), what each flag means (s1_meaning, s2_meaning) beside its name, each channel's unit
(instead of guessing it from the name) and the redlines' limits, drawn on signals.png and on the
redline's residual figure. --lambda still overrides lambda per detector.

Time is in seconds from the recording's first sample (from the outputs' first sample when no
recording is given), so that labels, outputs and episodes line up. Labelled intervals are shaded,
faults red and commanded transients grey; stretches where a detector is not monitoring
(warming_up, calibrating, disarmed, input_invalid) are hatched, so that "no flag" there is not read
as "no fault". Without --config, channel units are guessed from the names Hotfire's simulator uses
(p_* pressures in Pa, q* mass flows in kg/s); --raw_channels plots every channel as written instead.

Run with Debian's /usr/bin/python3 (numpy, matplotlib); prints the paths it writes.
"""

import argparse
import os
import re
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import hotfire_config  # noqa: E402  (next to this script)
import hotfire_csv  # noqa: E402

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

WIDTH_IN = 10.0
LANE_HEIGHT_IN = 2.0
DPI = 120
FAULT_COLOR = "tab:red"
TRANSIENT_COLOR = "0.55"
S1_COLOR = "tab:blue"
S2_COLOR = "tab:orange"
# Hatches for the states in which a detector does not decide (detector_output.h).
NOT_MONITORING_HATCH = {
    "warming_up": "..",
    "calibrating": "\\\\\\",
    "disarmed": "///",
    "input_invalid": "xxx",
}
NOT_MONITORING_COLOR = "0.35"
PA_PER_BAR = 1e5


# ---------------------------------------------------------------------------------------------
# Time and intervals.

class Timebase:
    """Seconds since t0_ns, and the optional window [lo, hi] the figures show."""

    def __init__(self, t0_ns, window):
        self.t0_ns = int(t0_ns)
        self.window = window  # (lo or None, hi or None) in seconds

    def seconds(self, ns):
        return (np.asarray(ns, dtype=np.int64) - self.t0_ns) / 1e9

    def visible(self, x):
        """Mask of the samples to draw: those in the window, plus one either side so that lines
        and steps reach the window's edges."""
        lo, hi = self.window
        keep = np.ones(x.shape, dtype=bool)
        if lo is not None:
            keep &= x >= lo
        if hi is not None:
            keep &= x <= hi
        grown = keep.copy()
        grown[:-1] |= keep[1:]
        grown[1:] |= keep[:-1]
        return grown

    def overlaps(self, start_ns, end_ns):
        """Whether [start_ns, end_ns] shows in the window."""
        lo, hi = self.window
        return ((lo is None or self.seconds(end_ns) >= lo) and (hi is None or self.seconds(start_ns) <= hi))

    def resolution(self, x):
        """A span of time well below one pixel of a figure's width, for merging runs."""
        if x.size == 0:
            return 0.0
        lo, hi = self.window
        lo = x[0] if lo is None else lo
        hi = x[-1] if hi is None else hi
        return max(hi - lo, 0.0) / 1500.0

    def apply(self, ax, x):
        lo, hi = self.window
        if x.size:
            lo = x[0] if lo is None else lo
            hi = x[-1] if hi is None else hi
            if hi > lo:
                ax.set_xlim(lo, hi)


def parse_time_window(text):
    """'30:60', '30:' or ':60' (seconds) -> (lo, hi), None for an open end."""
    parts = text.split(":")
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"--time_window: expected 'start:end' in seconds, got '{text}'")
    try:
        lo, hi = (float(p) if p.strip() else None for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--time_window: '{text}' is not 'start:end' in seconds") from None
    if lo is not None and hi is not None and not hi > lo:
        raise argparse.ArgumentTypeError(f"--time_window: end must be after start, got '{text}'")
    return lo, hi


def runs(mask):
    """(first, last + 1) index pairs of the runs of True in `mask`."""
    padded = np.concatenate(([False], np.asarray(mask, dtype=bool), [False]))
    edges = np.flatnonzero(padded[1:] != padded[:-1])
    return edges[0::2], edges[1::2]


def spans(x, mask, resolution=0.0):
    """(start, width) in seconds of the runs of `mask`; a sample's state lasts until the next one.

    Runs closer than `resolution` seconds are merged: thousands of one-sample runs (a sensor
    dropping out every few samples) would otherwise be thousands of patches, none of them visible.
    """
    if x.size == 0:
        return []
    first, end = runs(mask)
    if first.size == 0:
        return []
    start = x[first]
    stop = np.where(end < x.size, x[np.minimum(end, x.size - 1)], x[-1])
    if resolution > 0 and start.size > 1:
        breaks = np.flatnonzero(start[1:] - stop[:-1] >= resolution)
        start = start[np.concatenate(([0], breaks + 1))]
        stop = stop[np.concatenate((breaks, [stop.size - 1]))]
    return list(zip(start, stop - start))


def add_bars(ax, bars, y, full_height=False, **style):
    """Rectangles [start, start + width] x [y0, y0 + height], as one collection.

    full_height: y is in axes fractions, so the bars span the axis whatever its data range. The
    collection never changes the axis' data limits (broken_barh's would, in data units).
    """
    y0, height = y
    verts = [[(x0, y0), (x0 + w, y0), (x0 + w, y0 + height), (x0, y0 + height)] for x0, w in bars]
    transform = ax.get_xaxis_transform() if full_height else ax.transData
    collection = PolyCollection(verts, transform=transform, **style)
    ax.add_collection(collection, autolim=False)
    return collection


def shade_labels(ax, labels, timebase, annotate=False):
    """Shades the labelled intervals over the whole height of `ax`; returns legend handles."""
    handles = []
    for kind, color, alpha, title in (("fault", FAULT_COLOR, 0.18, "fault"),
                                      ("commanded_transient", TRANSIENT_COLOR, 0.25, "commanded transient")):
        chosen = [lb for lb in labels if lb.kind == kind and timebase.overlaps(lb.start_ns, lb.end_ns)]
        if not chosen:
            continue
        bars = [(timebase.seconds(lb.start_ns), max(timebase.seconds(lb.end_ns) - timebase.seconds(lb.start_ns), 0.0))
                for lb in chosen]
        add_bars(ax, bars, (0, 1), full_height=True, facecolor=color, alpha=alpha, edgecolor=color,
                 linewidth=0.5, zorder=0)
        names = ", ".join(dict.fromkeys(lb.name for lb in chosen))
        handles.append(Patch(facecolor=color, alpha=alpha + 0.1, label=f"{title}: {names}"))
        if annotate:
            for label, (start, width) in zip(chosen, bars):
                ax.annotate(label.name, xy=(start + width / 2, 1.0), xycoords=("data", "axes fraction"),
                            xytext=(0, 2), textcoords="offset points", ha="center", va="bottom",
                            fontsize="x-small", color="darkred" if kind == "fault" else "0.3",
                            annotation_clip=True)
    return handles


def shade_not_monitoring(ax, x, state, timebase, y=(0, 1)):
    """Hatches the stretches where the detector does not decide; returns legend handles."""
    handles = []
    resolution = timebase.resolution(x)
    for name, hatch in NOT_MONITORING_HATCH.items():
        mask = state == hotfire_csv.STATES.index(name)
        if not mask.any():
            continue
        add_bars(ax, spans(x, mask, resolution), y, full_height=True, facecolor="none",
                 edgecolor=NOT_MONITORING_COLOR, hatch=hatch, linewidth=0.4, alpha=0.45, zorder=1)
        handles.append(Patch(facecolor="white", edgecolor=NOT_MONITORING_COLOR, hatch=hatch,
                             label=f"not monitoring: {name}"))
    return handles


# ---------------------------------------------------------------------------------------------
# Figures.

def new_figure(lanes, height_per_lane=LANE_HEIGHT_IN, extra_height=1.0):
    height = max(4.0, lanes * height_per_lane + extra_height)
    fig, axes = plt.subplots(lanes, 1, sharex=True, figsize=(WIDTH_IN, height), dpi=DPI, squeeze=False)
    return fig, list(axes[:, 0])


def finish_axis(ax, handles):
    ax.grid(True, which="major", linewidth=0.5, alpha=0.6)
    if handles:
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                  fontsize="small", framealpha=0.9)


def save(fig, out_dir, name, written, outside_legend=False):
    path = os.path.join(out_dir, name)
    fig.tight_layout()
    # A legend outside the figure needs the tight box, which draws the figure twice: only then.
    extra = {"bbox_inches": "tight", "pad_inches": 0.1} if outside_legend else {}
    fig.savefig(path, dpi=DPI, **extra)
    plt.close(fig)
    written.append(path)


def file_part(name):
    return re.sub(r"[^A-Za-z0-9_.-]", "_", name)


def titled(args, text):
    return f"{args.title}: {text}" if args.title else text


def is_pressure(name):
    """Hotfire's simulator names pressures p_in, p_out, ... and writes them in Pa."""
    return re.match(r"^[pP](_|\d|$)", name) is not None


def is_mass_flow(name):
    """... and mass flows q, q_out, ... in kg/s."""
    return re.match(r"^[qQ](_|\d|$)", name) is not None


QUANTITY_AXES = (  # quantity -> (axis label, SI -> plotted unit); others are plotted in their own unit
    ("pressure", "pressure (bar)", 1.0 / PA_PER_BAR),
    ("mass_flow", "mass flow (kg/s)", 1.0),
)


def as_recorded(channel, values):
    return values


def channel_groups(names, raw, config=None):
    """[(axis label, [channels], to_axis)] for signals.png; to_axis(channel, values) converts a
    channel's values as recorded to the axis' unit."""
    if raw:
        return [(name, [name], as_recorded) for name in names]
    if config is not None:
        groups = []
        known = [n for n in names if n in config.channels]
        for quantity, label, from_si in QUANTITY_AXES:
            members = [n for n in known if config.channels[n].quantity == quantity]
            if members:
                # Each member converts from its own unit, through SI, to the axis' unit.
                groups.append((label, members, lambda c, v, k=from_si: config.channels[c].to_si(v) * k))
        grouped = {n for _, members, _ in groups for n in members}
        for n in names:
            if n not in grouped:
                unit = config.channels[n].unit if n in config.channels else ""
                groups.append((f"{n} ({unit})" if unit else n, [n], as_recorded))
        return groups
    pressures = [n for n in names if is_pressure(n)]
    flows = [n for n in names if is_mass_flow(n)]
    groups = []
    if pressures:
        groups.append(("pressure (bar)", pressures, lambda c, v: v / PA_PER_BAR))
    if flows:
        groups.append(("mass flow (kg/s)", flows, as_recorded))
    groups += [(name, [name], as_recorded) for name in names if name not in pressures and name not in flows]
    return groups


def redline_lines(config, channel):
    """[(label, value in the channel's recorded unit)] of the redlines on `channel`."""
    if config is None:
        return []
    out = []
    for d in config.detectors.values():
        if d.kind == "redline" and d.redline_channel == channel:
            for label, value in (("high", d.redline_high), ("low", d.redline_low)):
                if value is not None:
                    out.append((f"{d.name}: {label} limit {value:g} {config.channels[channel].unit}".rstrip(), value))
    return out


def flag_label(sum_name, flag_name, meaning):
    """'S2: flow_coefficient_low (leak or blockage upstream)': the engine's name, then what it means."""
    return f"{sum_name}: {flag_name} ({meaning})" if meaning else f"{sum_name}: {flag_name}"


def meanings(config, name):
    if config is None or name not in config.detectors:
        return "", ""
    d = config.detectors[name]
    return d.s1_meaning, d.s2_meaning


def cusum_threshold(args, config, name):
    """(λ or None, a phrase for the figure's title): --lambda first, then the configuration."""
    lam = args.lambdas.get(name, args.lambdas.get(None))
    if lam is not None:
        return lam, f"λ = {lam:g} (--lambda)"
    if config is not None and name in config.detectors:
        d = config.detectors[name]
        if d.threshold_factor is not None:
            return d.threshold_factor, f"λ = {d.threshold_factor:g} ({d.threshold_source})"
        return None, f"λ not shown: {d.threshold_source}"
    return None, "threshold λ·δ not shown (--lambda or --config)"


def plot_signals(args, recording, labels, timebase, written):
    names = list(recording.channels)
    if args.channels:
        unknown = [c for c in args.channels if c not in recording.channels]
        if unknown:
            raise ValueError(f"--channels: no channel {', '.join(repr(c) for c in unknown)} in {recording.path} "
                             f"(channels: {', '.join(names)})")
        names = args.channels
    elif not args.raw_channels:
        # The paper's Fig. 1-3 show pressures and mass flow; other channels only when asked for.
        if args.run_config is not None:
            shown = [n for n in names if n in args.run_config.channels
                     and args.run_config.channels[n].quantity in ("pressure", "mass_flow")]
        else:
            shown = [n for n in names if is_pressure(n) or is_mass_flow(n)]
        names = shown or names
    groups = channel_groups(names, args.raw_channels, args.run_config)
    x_all = timebase.seconds(recording.time_ns)
    keep = timebase.visible(x_all)
    x = x_all[keep]
    fig, axes = new_figure(len(groups), height_per_lane=1.9)
    for i, (ax, (ylabel, channels, to_axis)) in enumerate(zip(axes, groups)):
        handles = []
        for channel in channels:
            (line,) = ax.plot(x, to_axis(channel, recording.channels[channel][keep]), linewidth=0.7, label=channel)
            handles.append(line)
            for label, value in redline_lines(args.run_config, channel):
                handles.append(ax.axhline(to_axis(channel, value), color=line.get_color(), linestyle="--",
                                          linewidth=1.0, label=label))
        handles += shade_labels(ax, labels, timebase, annotate=(i == 0))
        ax.set_ylabel(ylabel)
        finish_axis(ax, handles)
    axes[-1].set_xlabel("time (s)")
    timebase.apply(axes[-1], x)
    axes[0].set_title(titled(args, "measured signals and labelled events"), pad=14 if labels else 6)
    save(fig, args.out_dir, "signals.png", written)


def fitted_ylim(ax, values_monitored, values_all):
    """Fits the y range to the samples where the detector monitors, so that an estimator's
    start-up swing does not flatten the part that matters; returns how many samples fall outside."""
    finite = values_monitored[np.isfinite(values_monitored)]
    if finite.size == 0:
        return 0
    lo, hi = float(finite.min()), float(finite.max())
    pad = 0.08 * (hi - lo) if hi > lo else max(abs(hi), 1.0) * 0.1
    lo, hi = lo - pad, hi + pad
    ax.set_ylim(lo, hi)
    every = values_all[np.isfinite(values_all)]
    return int(np.count_nonzero((every < lo) | (every > hi)))


def plot_residual(args, det, outputs, labels, timebase, written):
    x_all = timebase.seconds(outputs.time_ns)
    keep = timebase.visible(x_all)
    x, r, delta, state = x_all[keep], det.residual[keep], det.delta[keep], det.state[keep]
    fig, (ax,) = new_figure(1)
    (line_r,) = ax.plot(x, r, color="tab:blue", linewidth=0.6, label="residual r(t)")
    (line_d,) = ax.plot(x, delta, color="black", linestyle=":", linewidth=1.1, label="+δ(t), −δ(t)")
    ax.plot(x, -delta, color="black", linestyle=":", linewidth=1.1)
    ax.axhline(0.0, color="0.3", linewidth=0.5)
    has_delta = bool(np.isfinite(delta).any())  # a redline has no CUSUM, hence no delta
    handles = [line_r, line_d] if has_delta else [line_r]
    config = args.run_config
    limits = config.redline_limits_si(det.name) if config is not None and det.name in config.detectors else []
    for label, value in limits:  # a redline's residual is its channel in SI: the limits in SI beside it
        handles.append(ax.axhline(value, color="tab:red", linestyle="--", linewidth=1.0, label=f"{label} (SI: {value:g})"))
    handles += shade_labels(ax, labels, timebase) + shade_not_monitoring(ax, x, state, timebase)
    if not args.full_scale:
        monitored = state == hotfire_csv.MONITORING
        limit_values = np.array([v for _, v in limits])
        clipped = fitted_ylim(ax, np.concatenate([r[monitored], delta[monitored], -delta[monitored], limit_values]),
                              np.concatenate([r, delta, -delta]))
        if clipped:
            # Said in the legend, where it covers no data.
            handles.append(Line2D([], [], linestyle="none", label=f"{clipped} values off scale: y fitted to\n"
                                  "the monitored samples (--full_scale)"))
    ax.set_ylabel("r(t), ±δ(t) (residual's unit)")
    ax.set_xlabel("time (s)")
    timebase.apply(ax, x)
    m1, m2 = meanings(args.run_config, det.name)
    what = "residual and adaptive CUSUM threshold ±δ (dotted)" if has_delta else "value (no CUSUM)"
    if limits:
        what += " and redline limits (dashed)"
    ax.set_title(titled(args, f"{det.name}: {what}\n"
                              f"{flag_label('S1', det.flag_s1_name, m1)}, {flag_label('S2', det.flag_s2_name, m2)}"),
                 fontsize="medium")
    finish_axis(ax, handles)
    save(fig, args.out_dir, f"residual_{file_part(det.name)}.png", written)


def episode_bars(episodes, detector, direction, timebase):
    return [(timebase.seconds(e.start_ns), max(timebase.seconds(e.end_ns) - timebase.seconds(e.start_ns), 0.0))
            for e in episodes
            if e.detector == detector and e.direction == direction and timebase.overlaps(e.start_ns, e.end_ns)]


def plot_flags(args, det, outputs, labels, episodes, timebase, written):
    x_all = timebase.seconds(outputs.time_ns)
    keep = timebase.visible(x_all)
    x, state = x_all[keep], det.state[keep]
    fig, axes = new_figure(2, height_per_lane=1.8)
    m1, m2 = meanings(args.run_config, det.name)
    lanes = (("s1", "S1", det.flag_s1[keep], det.flag_s1_name, S1_COLOR, m1),
             ("s2", "S2", det.flag_s2[keep], det.flag_s2_name, S2_COLOR, m2))
    for ax, (direction, sum_name, flag, flag_name, color, meaning) in zip(axes, lanes):
        (step,) = ax.step(x, flag.astype(float), where="post", color=color, linewidth=0.9,
                          label=f"{flag_label(sum_name + ' flag', flag_name, meaning)}")
        add_bars(ax, spans(x, flag, timebase.resolution(x)), (0, 1), facecolor=color, alpha=0.35, linewidth=0)
        handles = [step]
        if episodes is not None:
            bars = episode_bars(episodes, det.name, direction, timebase)
            if bars:
                add_bars(ax, bars, (1.12, 0.1), facecolor="black", edgecolor="black", linewidth=0.6)
            handles.append(Patch(facecolor="black", label=f"alarm episodes ({len(bars)})"))
        # Labels and states are the same in both lanes: their legend entries go with the top one.
        shared = shade_labels(ax, labels, timebase, annotate=(direction == "s1"))
        shared += shade_not_monitoring(ax, x, state, timebase)
        if direction == "s1":
            handles += shared
        ax.set_ylim(-0.08, 1.3)
        ax.set_yticks([0, 1])
        ax.set_ylabel(f"{sum_name} flag")
        finish_axis(ax, handles)
    axes[-1].set_xlabel("time (s)")
    timebase.apply(axes[-1], x)
    axes[0].set_title(titled(args, f"{det.name}: detection flags\n{flag_label('S1', det.flag_s1_name, m1)}, "
                                   f"{flag_label('S2', det.flag_s2_name, m2)}"), fontsize="medium", pad=14 if labels else 6)
    save(fig, args.out_dir, f"flags_{file_part(det.name)}.png", written)


def plot_cusum(args, det, outputs, labels, timebase, written):
    x_all = timebase.seconds(outputs.time_ns)
    keep = timebase.visible(x_all)
    x, state = x_all[keep], det.state[keep]
    lam, threshold = cusum_threshold(args, args.run_config, det.name)
    fig, (ax,) = new_figure(1)
    (l1,) = ax.plot(x, det.s1[keep], color=S1_COLOR, linewidth=0.8, label=f"S1 ({det.flag_s1_name})")
    (l2,) = ax.plot(x, det.s2[keep], color=S2_COLOR, linewidth=0.8, label=f"S2 ({det.flag_s2_name})")
    handles = [l1, l2]
    if lam is not None:
        (lt,) = ax.plot(x, lam * det.delta[keep], color="black", linestyle="--", linewidth=0.9,
                        label=f"λ·δ(t), λ = {lam:g}")
        handles.append(lt)
    handles += shade_labels(ax, labels, timebase) + shade_not_monitoring(ax, x, state, timebase)
    if not args.full_scale:
        monitored = state == hotfire_csv.MONITORING
        sums = [det.s1[keep], det.s2[keep]] + ([lam * det.delta[keep]] if lam is not None else [])
        fitted_ylim(ax, np.concatenate([v[monitored] for v in sums]), np.concatenate(sums))
    ax.set_ylabel("CUSUM sum (residual's unit)")
    ax.set_xlabel("time (s)")
    timebase.apply(ax, x)
    ax.set_title(titled(args, f"{det.name}: CUSUM sums S1, S2 of Eq. (7); threshold λ·δ, {threshold}"),
                 fontsize="medium")
    finish_axis(ax, handles)
    save(fig, args.out_dir, f"cusum_{file_part(det.name)}.png", written)


def plot_overview(args, detectors, outputs, labels, episodes, timebase, written):
    x_all = timebase.seconds(outputs.time_ns)
    keep = timebase.visible(x_all)
    x = x_all[keep]
    n = len(detectors)
    fig, (ax,) = new_figure(1, height_per_lane=0.62 * n, extra_height=1.4)
    ticks, ticklabels = [], []
    for i, det in enumerate(detectors):
        base = n - 1 - i  # first detector on top
        ax.axhline(base - 0.5, color="0.4", linewidth=0.6)
        for direction, flag, color, y0, flag_name in (
                ("s1", det.flag_s1[keep], S1_COLOR, base, det.flag_s1_name),
                ("s2", det.flag_s2[keep], S2_COLOR, base - 0.42, det.flag_s2_name)):
            bars = spans(x, flag, timebase.resolution(x))
            if bars:
                add_bars(ax, bars, (y0, 0.42), facecolor=color, edgecolor=color, linewidth=0.6, zorder=3)
            ticks.append(y0 + 0.21)
            # The detector's name heads its lane; each half names its flag.
            label = f"{det.name}\n{flag_name}" if direction == "s1" else flag_name
            if episodes is not None:
                count = len(episode_bars(episodes, det.name, direction, timebase))
                label += f" ({count} ep.)"
            ticklabels.append(label)
        state = det.state[keep]
        monitoring = state == hotfire_csv.MONITORING
        not_monitoring = spans(x, ~monitoring, timebase.resolution(x))
        if not_monitoring:
            add_bars(ax, not_monitoring, (base - 0.46, 0.92), facecolor="none", edgecolor=NOT_MONITORING_COLOR,
                     hatch="///", linewidth=0.3, alpha=0.45, zorder=2)
    ax.set_ylim(-0.5, n - 0.5)
    ax.set_yticks(ticks)
    ax.set_yticklabels(ticklabels, fontsize="small")
    handles = [Patch(facecolor=S1_COLOR, label="S1 flag raised"),
               Patch(facecolor=S2_COLOR, label="S2 flag raised"),
               Patch(facecolor="white", edgecolor=NOT_MONITORING_COLOR, hatch="///", label="not monitoring")]
    handles += shade_labels(ax, labels, timebase, annotate=True)
    ax.grid(True, axis="x", linewidth=0.5, alpha=0.6)
    # Below the figure, so the lanes keep the width; savefig's tight box takes it in.
    fig.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=min(len(handles), 5),
               fontsize="small", framealpha=0.9)
    ax.set_xlabel("time (s)")
    timebase.apply(ax, x)
    title = f"detection flags of {n} detector{'s' if n != 1 else ''} (upper half of a lane: S1, lower: S2"
    title += ", ep. = alarm episodes)" if episodes is not None else ")"
    ax.set_title(titled(args, title), fontsize="medium", pad=14 if labels else 6)
    save(fig, args.out_dir, "flags_overview.png", written, outside_legend=True)


# ---------------------------------------------------------------------------------------------
# Command line.

def parse_lambdas(text):
    """'2' (every detector) or 'ekf_std=2,rls_max=7' -> {name or None: lambda}."""
    out = {}
    for part in text.split(","):
        name, _, value = part.rpartition("=")
        try:
            lam = float(value)
        except ValueError:
            raise argparse.ArgumentTypeError(f"--lambda: '{value}' is not a number (in '{text}')") from None
        if not lam > 0:
            raise argparse.ArgumentTypeError(f"--lambda: must be > 0, got {value}")
        out[name or None] = lam
    return out


def comma_list(text):
    return [item for item in (s.strip() for s in text.split(",")) if item]


def parse_args(argv):
    parser = argparse.ArgumentParser(
        description="Write the paper-style figures of a Hotfire run (PNG, printed as written).")
    parser.add_argument("--recording", help="recording.csv (signals.png; its first sample is t = 0)")
    parser.add_argument("--labels", help="labels.csv: intervals shaded on every figure")
    parser.add_argument("--outputs", help="outputs.csv from `hotfire detect` (residual, flags, cusum figures)")
    parser.add_argument("--episodes", help="episodes.csv from `hotfire detect`: drawn over the flags")
    parser.add_argument("--config", help="the run configuration (JSON) the outputs came from: λ, flag meanings, "
                        "channel units and redline limits from it; implies --cusum")
    parser.add_argument("--out_dir", required=True, help="directory for the PNGs (created if missing)")
    parser.add_argument("--detectors", type=comma_list, help="comma-separated detector names (default: all)")
    parser.add_argument("--title", default="", help="prefix of every figure's title, e.g. the run's name")
    parser.add_argument("--time_window", type=parse_time_window, default=(None, None),
                        help="'start:end' in seconds from t = 0, either end may be empty")
    parser.add_argument("--channels", type=comma_list, help="recording channels for signals.png "
                        "(default: the pressures and flows, or every channel if there are none)")
    parser.add_argument("--raw_channels", action="store_true",
                        help="plot channels as written, one axis each, without guessing units from names")
    parser.add_argument("--summary", action="store_true",
                        help="also flags_overview.png: one lane per detector")
    parser.add_argument("--cusum", action="store_true", help="also cusum_<detector>.png (implied by --lambda)")
    parser.add_argument("--lambda", dest="lambdas", type=parse_lambdas, default={},
                        help="lambda of Eq. (7) to draw lambda*delta on cusum figures: '2' or 'name=2,name2=7'")
    parser.add_argument("--full_scale", action="store_true",
                        help="residual y axes span every sample, not only the monitored ones")
    args = parser.parse_args(argv)
    if not args.recording and not args.outputs:
        parser.error("nothing to plot: give --recording and/or --outputs")
    if args.lambdas or args.config:
        args.cusum = True
    return args


def run(args):
    args.run_config = hotfire_config.read_run_config(args.config) if args.config else None
    recording = hotfire_csv.read_recording(args.recording) if args.recording else None
    outputs = hotfire_csv.read_outputs(args.outputs) if args.outputs else None
    labels = hotfire_csv.read_labels(args.labels) if args.labels else []
    episodes = hotfire_csv.read_episodes(args.episodes) if args.episodes else None

    if recording is not None and recording.time_ns.size:
        t0 = recording.time_ns[0]
    elif outputs is not None and outputs.time_ns.size:
        t0 = outputs.time_ns[0]
    else:
        raise ValueError("no samples to plot: the recording and outputs are empty")
    timebase = Timebase(t0, args.time_window)

    detectors = []
    if outputs is not None:
        names = args.detectors or outputs.names
        missing = [n for n in names if n not in outputs.names]
        if missing:
            raise ValueError(f"--detectors: no detector {', '.join(repr(n) for n in missing)} in {outputs.path} "
                             f"(detectors: {', '.join(outputs.names)})")
        detectors = [outputs.detector(n) for n in names]
        unknown = [n for n in args.lambdas if n is not None and n not in outputs.names]
        if unknown:
            raise ValueError(f"--lambda: no detector {', '.join(repr(n) for n in unknown)} in {outputs.path}")
        if args.run_config is not None:
            absent = [n for n in outputs.names if n not in args.run_config.detectors]
            if absent:
                raise ValueError(f"--config: {args.config} has no detector {', '.join(repr(n) for n in absent)} of "
                                 f"{outputs.path}: is it the configuration these outputs came from?")
    elif args.detectors or args.summary or (args.cusum and not args.config):
        raise ValueError("--detectors, --summary, --cusum and --lambda need --outputs")

    os.makedirs(args.out_dir, exist_ok=True)
    written = []
    if recording is not None:
        plot_signals(args, recording, labels, timebase, written)
    for det in detectors:
        plot_residual(args, det, outputs, labels, timebase, written)
        plot_flags(args, det, outputs, labels, episodes, timebase, written)
        if args.cusum and np.isfinite(det.delta).any():  # a redline has no CUSUM: nothing to show
            plot_cusum(args, det, outputs, labels, timebase, written)
    if args.summary and detectors:
        plot_overview(args, detectors, outputs, labels, episodes, timebase, written)
    return written


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        written = run(args)
    except (hotfire_csv.CsvFormatError, hotfire_config.ConfigError, OSError, ValueError) as e:
        print(f"plot_figures: error: {e}", file=sys.stderr)
        return 1
    for path in written:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
