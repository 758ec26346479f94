"""Reading what the offline tools read: a run configuration (JSON, protobuf's JSON mapping) and a
CSV recording (formats/recording_csv.h: a `time_ns` or `time_s` first column, then one column
per channel; ',' or ';' separated; empty cells and "nan" are NaN).

Numbers are parsed with Python's float(), which rounds correctly, as the C++ reader does, so the
samples streamed are the very doubles `hotfire detect` reads from the same file.
"""

from __future__ import annotations

import csv
import json
import os
from typing import Any, Dict, List, Tuple, Union

import numpy as np
from numpy.typing import NDArray
from google.protobuf import json_format

from ._stubs import run_config_pb2

# What load_config accepts: a path, JSON text, a dict of the JSON, or the message itself.
ConfigLike = Union[str, "os.PathLike[str]", Dict[str, Any], run_config_pb2.RunConfig]

# Keys of before v1's renames, still read (formats/include/hotfire/formats/legacy_json_keys.h):
# Cusum.lambda is threshold_factor now. Only object keys are renamed, at any depth.
_LEGACY_CONFIG_KEYS = {"lambda": "threshold_factor"}


def _renamed_legacy_keys(value: Any) -> Any:
    if isinstance(value, dict):
        return {_LEGACY_CONFIG_KEYS.get(k, k): _renamed_legacy_keys(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_renamed_legacy_keys(v) for v in value]
    return value


def load_config(config: ConfigLike) -> run_config_pb2.RunConfig:
    """A hotfire.v1.RunConfig from a path to a JSON file, a JSON string, a dict, or a RunConfig.

    The old key "lambda" of a detector's cusum is read as "threshold_factor"."""
    if isinstance(config, run_config_pb2.RunConfig):
        return config
    if isinstance(config, dict):
        return json_format.ParseDict(_renamed_legacy_keys(config), run_config_pb2.RunConfig())
    if isinstance(config, (str, os.PathLike)) and os.path.exists(config):
        with open(config, encoding="utf-8") as f:
            text = f.read()
        source = str(config)
    else:
        text, source = str(config), "configuration"
    try:
        data = json.loads(text)
    except ValueError as e:
        raise ValueError("%s: invalid JSON: %s" % (source, e)) from None
    try:
        return json_format.ParseDict(_renamed_legacy_keys(data), run_config_pb2.RunConfig())
    except json_format.ParseError as e:
        raise ValueError("%s: %s" % (source, e)) from None


def _time_s_to_ns(cell: str, path: Union[str, "os.PathLike[str]"], line: int) -> int:
    text = cell.strip()
    negative = text.startswith("-")
    digits = text.lstrip("+-")
    whole, _, frac = digits.partition(".")
    if (whole.isdigit() or (whole == "" and frac)) and (frac == "" or frac.isdigit()) and len(frac) <= 9:
        ns = int(whole or "0") * 1_000_000_000 + int((frac + "000000000")[:9])
        return -ns if negative else ns
    try:
        return int(round(float(text) * 1e9))
    except ValueError:
        raise ValueError("%s:%d:1: '%s' is not a time in seconds" % (path, line, cell)) from None


def read_recording(path: Union[str, "os.PathLike[str]"]) -> Tuple[NDArray[np.int64], Dict[str, NDArray[np.float64]]]:
    """(t_ns int64 array, {channel: float64 array}) from a CSV recording."""
    with open(path, newline="", encoding="utf-8") as f:
        first = f.readline()
        separator = ";" if ";" in first else ","
        header = [c.strip() for c in first.rstrip("\r\n").split(separator)]
        if not header or header[0] not in ("time_ns", "time_s"):
            raise ValueError("%s:1:1: the first column must be time_ns or time_s, got '%s'"
                             % (path, header[0] if header else ""))
        names = header[1:]
        times: List[int] = []
        rows: List[List[float]] = []
        for number, cells in enumerate(csv.reader(f, delimiter=separator), start=2):
            if not cells or (len(cells) == 1 and not cells[0].strip()):
                continue
            if len(cells) != len(header):
                raise ValueError("%s:%d: %d cells, the header has %d" % (path, number, len(cells), len(header)))
            if header[0] == "time_ns":
                try:
                    times.append(int(cells[0]))
                except ValueError:
                    raise ValueError("%s:%d:1: '%s' is not an integer number of ns"
                                     % (path, number, cells[0])) from None
            else:
                times.append(_time_s_to_ns(cells[0], path, number))
            row: List[float] = []
            for column, cell in enumerate(cells[1:], start=2):
                cell = cell.strip()
                try:
                    row.append(float(cell) if cell else float("nan"))
                except ValueError:
                    raise ValueError("%s:%d:%d: '%s' is not a number" % (path, number, column, cell)) from None
            rows.append(row)
    values = np.array(rows, dtype=np.float64).reshape(len(rows), len(names))
    return np.array(times, dtype=np.int64), {name: values[:, i].copy() for i, name in enumerate(names)}


def config_to_dict(config: run_config_pb2.RunConfig) -> Dict[str, Any]:
    result: Dict[str, Any] = json.loads(json_format.MessageToJson(config))
    return result
