"""What the figures need from a Hotfire run configuration (docs/configuration.md), read from its JSON.

The engine reads configurations through protobuf's JSON mapping (formats/run_config_json.h); this
module reads only the few fields plotting uses, with the engine's defaults, and checks nothing else
(`hotfire config check` does): per channel its unit, per detector its kind, the threshold factor λ
of Eq. (7) with where it comes from, the meanings of its flags and a redline's limits.

Units convert to SI as core/src/units.cc does (value_si = value * scale + offset); the table below
is the engine's, and tests/python/test_plot_figures.py checks it against `hotfire detect`.
"""

import dataclasses
import json

# Exact SI definitions, as core/src/units.cc: 1 bar = 1e5 Pa; 1 psi = 6894.757293168 Pa (NIST SP
# 811, B.8); 0 degC = 273.15 K; 1 l/min = 1e-3/60 m^3/s. (quantity, scale, offset).
UNITS = {
    "": ("other", 1.0, 0.0),
    "Pa": ("pressure", 1.0, 0.0),
    "kPa": ("pressure", 1e3, 0.0),
    "bar": ("pressure", 1e5, 0.0),
    "MPa": ("pressure", 1e6, 0.0),
    "psi": ("pressure", 6894.757293168, 0.0),
    "kg/s": ("mass_flow", 1.0, 0.0),
    "g/s": ("mass_flow", 1e-3, 0.0),
    "m3/s": ("volume_flow", 1.0, 0.0),
    "l/min": ("volume_flow", 1e-3 / 60.0, 0.0),
    "K": ("temperature", 1.0, 0.0),
    "degC": ("temperature", 1.0, 273.15),
    "1": ("other", 1.0, 0.0),
    "g": ("other", 1.0, 0.0),
    "A": ("other", 1.0, 0.0),
    "V": ("other", 1.0, 0.0),
}
KINDS = ("signal", "passthrough", "rls", "ekf", "redline", "multivariate", "group")
CUSUM_KINDS = ("signal", "passthrough", "rls", "ekf", "multivariate")
DEFAULT_THRESHOLD_FACTOR = 2.0  # Cusum.threshold_factor's default (proto/hotfire/v1/run_config.proto)


class ConfigError(ValueError):
    """A configuration this module cannot read; the message names the file and the field."""


@dataclasses.dataclass
class Channel:
    name: str
    unit: str
    quantity: str  # "pressure", "mass_flow", "volume_flow", "temperature", "other"

    def to_si(self, value):
        _, scale, offset = UNITS[self.unit]
        return value * scale + offset


@dataclasses.dataclass
class DetectorSettings:
    name: str
    kind: str
    threshold_factor: float = None  # λ of Eq. (7); None: no CUSUM, or derived (see threshold_source)
    threshold_source: str = ""      # "configuration", "default" or why λ is not in the file
    s1_meaning: str = ""
    s2_meaning: str = ""
    redline_channel: str = None     # redlines: the channel and its limits in the channel's unit
    redline_low: float = None
    redline_high: float = None


@dataclasses.dataclass
class RunSettings:
    path: str
    channels: dict   # name -> Channel
    detectors: dict  # name -> DetectorSettings, in the file's order

    def redline_limits_si(self, detector):
        """[(label, value in SI)] of a redline's limits (what its residual is compared with)."""
        d = self.detectors[detector]
        if d.kind != "redline":
            return []
        channel = self.channels[d.redline_channel]
        out = []
        for label, value in (("high limit", d.redline_high), ("low limit", d.redline_low)):
            if value is not None:
                out.append((f"{label} {value:g} {channel.unit}".rstrip(), channel.to_si(value)))
        return out


def _number(path, where, value):
    if isinstance(value, str):
        if value == "auto":
            raise ConfigError(f"{path}: {where} is \"auto\": this is a template for `hotfire tune`; plot with the "
                              "configuration tune wrote")
        try:
            return float(value)  # protobuf's JSON mapping accepts numbers as strings
        except ValueError:
            raise ConfigError(f"{path}: {where}: '{value}' is not a number") from None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{path}: {where}: expected a number, got {json.dumps(value)}")
    return float(value)


def _kind(path, where, detector):
    kinds = [k for k in KINDS if k in detector]
    if len(kinds) != 1:
        raise ConfigError(f"{path}: {where}: expected exactly one of {', '.join(KINDS)}, got "
                          f"{', '.join(kinds) if kinds else 'none'}")
    return kinds[0]


def _threshold(path, where, kind, cusum):
    """(λ or None, where it comes from)."""
    if kind not in CUSUM_KINDS:
        return None, f"a {kind} has no CUSUM"
    target = _number(path, f"{where}.cusum.target_false_alarms_per_hour",
                     cusum.get("target_false_alarms_per_hour", cusum.get("targetFalseAlarmsPerHour", 0)))
    if target > 0:
        return None, (f"derived by the engine from target_false_alarms_per_hour = {target:g}, not written in the "
                      "configuration (`hotfire sessions get` shows it; --lambda draws it)")
    for key in ("threshold_factor", "thresholdFactor", "lambda"):  # "lambda": the old key, still read
        if key in cusum:
            return _number(path, f"{where}.cusum.{key}", cusum[key]), "configuration"
    return DEFAULT_THRESHOLD_FACTOR, "default"


def parse_run_config(text, path):
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise ConfigError(f"{path}:{e.lineno}:{e.colno}: not JSON: {e.msg}") from None
    if not isinstance(doc, dict):
        raise ConfigError(f"{path}: expected a JSON object (a run configuration)")
    channels = {}
    for i, c in enumerate(doc.get("channels", [])):
        name, unit = c.get("name", ""), c.get("unit", "")
        if unit not in UNITS:
            raise ConfigError(f"{path}: channels[{i}].unit: unknown unit '{unit}' (known: "
                              f"{', '.join(u for u in UNITS if u)})")
        channels[name] = Channel(name, unit, UNITS[unit][0])
    detectors = {}
    for i, d in enumerate(doc.get("detectors", [])):
        where = f"detectors[{i}]"
        name = d.get("name", "")
        kind = _kind(path, where, d)
        lam, source = _threshold(path, where, kind, d.get("cusum", {}))
        settings = DetectorSettings(name, kind, lam, source, d.get("s1_meaning", d.get("s1Meaning", "")),
                                    d.get("s2_meaning", d.get("s2Meaning", "")))
        if kind == "redline":
            r = d["redline"]
            settings.redline_channel = r.get("channel", "")
            if settings.redline_channel not in channels:
                raise ConfigError(f"{path}: {where}.redline.channel: no channel '{settings.redline_channel}' "
                                  f"(channels: {', '.join(channels)})")
            if "low" in r:
                settings.redline_low = _number(path, f"{where}.redline.low", r["low"])
            if "high" in r:
                settings.redline_high = _number(path, f"{where}.redline.high", r["high"])
        detectors[name] = settings
    return RunSettings(path, channels, detectors)


def read_run_config(path):
    with open(path, "r", encoding="utf-8") as f:
        return parse_run_config(f.read(), str(path))
