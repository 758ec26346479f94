"""Readers for the CSV files Hotfire writes: recordings, labels, per-sample outputs, episodes.

The dialect is the one formats/include/hotfire/formats/csv_text.h defines for the C++ side: no
quoting, CRLF or LF line endings, a UTF-8 byte-order mark skipped, empty lines skipped, spaces
and tabs around a cell ignored, "nan", "inf" and "-inf" accepted. Errors are CsvFormatError
(a ValueError) with the message "<file>:<line>:<column>: <what>", column being the 1-based field
number, as the C++ readers report them.

Times stay int64 nanoseconds (epoch times do not fit a float's 53 bits); values are float64
arrays, flags bool arrays, detector states and input faults int8 codes into STATES and
INPUT_FAULTS (the enum values of core/include/hotfire/detector_output.h).

Cells are parsed one by one with float()/int(), row by row into preallocated arrays: for 60k
rows of 50 columns (about 1.5 s) that measured as fast as np.fromstring on the whole text, and
every error can name its cell. Where Python's float() and int() are more lenient than the C++
reader ("+1", "1_0"), so is this one: it reads Hotfire's files, it does not validate them.

Plain functions returning plain values; no shared state (thread-compatible).
"""

import dataclasses

import numpy as np

# The names DetectorStateName / InputFaultName print, indexed by the enum's value.
STATES = ("warming_up", "calibrating", "monitoring", "disarmed", "input_invalid")
INPUT_FAULTS = ("none", "not_finite", "negative_pressure_drop", "non_positive_flow", "time_not_increasing")
MONITORING = STATES.index("monitoring")

LABEL_KINDS = ("fault", "commanded_transient")
DIRECTIONS = ("s1", "s2")

# Per-detector column suffixes of outputs.csv, in order; None marks the two flag columns, whose
# names are the flags' physical names ("p_out_below_model").
OUTPUT_SUFFIXES = ("residual", "delta", "s1", "s2", None, None, "state", "input_fault", "estimate", "nis",
                   "covariance", "delta_at_floor")
COLUMNS_PER_DETECTOR = len(OUTPUT_SUFFIXES)
_FLOOR_OFFSET = 11
_FLAG_OFFSETS = (4, 5, _FLOOR_OFFSET)  # the 0/1 columns: the two flags and delta_at_floor
_STATE_OFFSET, _FAULT_OFFSET = 6, 7

_INT64_MIN, _INT64_MAX = -(2**63), 2**63 - 1


class CsvFormatError(ValueError):
    """A file that is not in the expected format; the message names file, line and column."""


def _error(path, line, column, what):
    where = f"{path}:{line}" if column is None else f"{path}:{line}:{column}"
    return CsvFormatError(f"{where}: {what}")


@dataclasses.dataclass
class Recording:
    path: str
    time_ns: np.ndarray  # int64, one per sample
    channels: dict       # channel name -> float64 array (NaN where the cell was empty or nan)


@dataclasses.dataclass
class Label:
    start_ns: int
    end_ns: int  # inclusive
    kind: str    # "fault" or "commanded_transient"
    name: str


@dataclasses.dataclass
class DetectorBlock:
    """One detector's 12 columns of outputs.csv."""
    name: str
    flag_s1_name: str  # physical names, e.g. "p_out_below_model"
    flag_s2_name: str
    residual: np.ndarray
    delta: np.ndarray
    s1: np.ndarray
    s2: np.ndarray
    flag_s1: np.ndarray      # bool
    flag_s2: np.ndarray      # bool
    state: np.ndarray        # int8 index into STATES
    input_fault: np.ndarray  # int8 index into INPUT_FAULTS
    estimate: np.ndarray
    nis: np.ndarray
    covariance: np.ndarray
    delta_at_floor: np.ndarray  # bool

    @property
    def monitoring(self):
        """True on the samples where the flags are decisions."""
        return self.state == MONITORING


@dataclasses.dataclass
class Outputs:
    path: str
    time_ns: np.ndarray  # int64
    detectors: list      # DetectorBlock, in file order

    @property
    def names(self):
        return [d.name for d in self.detectors]

    def detector(self, name):
        for block in self.detectors:
            if block.name == name:
                return block
        raise KeyError(f"{self.path}: no detector named '{name}' (detectors: {', '.join(self.names)})")


@dataclasses.dataclass
class Episode:
    detector: str
    direction: str  # "s1" or "s2"
    flag: str       # physical flag name
    start_ns: int
    end_ns: int


# ---------------------------------------------------------------------------------------------
# Lines and cells.

class _Table:
    """A file's header cells and its non-empty body lines with their 1-based numbers."""

    def __init__(self, path, separators=(",",)):
        self.path = str(path)
        try:
            with open(self.path, "r", encoding="utf-8-sig", newline="") as f:
                text = f.read()
        except UnicodeDecodeError as e:
            raise CsvFormatError(f"{self.path}: not UTF-8 text ({e.reason} at byte {e.start})") from None
        lines = [(number, line.rstrip("\r"))
                 for number, line in enumerate(text.split("\n"), start=1) if line.strip(" \t\r")]
        if not lines:
            raise _error(self.path, 1, None, "empty file: expected a header line")
        self.header_number, header_line = lines[0]
        # The separator is the first of `separators` found in the header (recordings: ',' or ';').
        self.sep = next((s for s in separators if s in header_line), separators[0])
        self.header = _split(header_line, self.sep)
        self.lines = lines[1:]

    def rows(self, width):
        """(line number, cells) per body line, each checked to have `width` cells."""
        sep = self.sep
        for number, line in self.lines:
            cells = line.split(sep)
            if " " in line or "\t" in line:
                cells = [cell.strip(" \t") for cell in cells]
            if len(cells) != width:
                raise _error(self.path, number, min(len(cells), width) + 1,
                             f"expected {width} fields as in the header, got {len(cells)}")
            yield number, cells


def _split(line, sep):
    return [cell.strip(" \t") for cell in line.split(sep)]


def _floats(path, number, cells, columns, empty_is_nan=False):
    """float(cells[c]) for c in columns; the error names the first bad cell."""
    try:
        return [float(cells[c]) for c in columns]
    except ValueError:
        pass
    out = []
    for c in columns:
        cell = cells[c]
        if cell == "" and empty_is_nan:
            out.append(float("nan"))
            continue
        try:
            out.append(float(cell))
        except ValueError:
            raise _error(path, number, c + 1, f"'{cell}' is not a number") from None
    return out


def _int64(path, number, column, cell, what="an integer number of nanoseconds"):
    try:
        value = int(cell)
    except ValueError:
        raise _error(path, number, column, f"'{cell}' is not {what}") from None
    if not _INT64_MIN <= value <= _INT64_MAX:
        raise _error(path, number, column, f"'{cell}' does not fit in 64 bits")
    return value


# ---------------------------------------------------------------------------------------------
# Recordings.

TIME_COLUMNS = ("time_ns", "time_s", "datetime")


def _datetime_ns(path, number, cell):
    value = None
    if len(cell) >= 19:
        try:
            value = np.datetime64(cell.replace(" ", "T"), "ns")
        except ValueError:
            pass
    if value is None or np.isnat(value):
        raise _error(path, number, 1, f"'{cell}' is not a date and time 'YYYY-MM-DD HH:MM:SS[.fff]' (UTC)")
    return int(value.astype(np.int64))


def _time_ns(path, number, time_column, cell):
    if time_column == "time_ns":
        return _int64(path, number, 1, cell)
    if time_column == "time_s":
        return int(round(_floats(path, number, [cell], [0])[0] * 1e9))
    return _datetime_ns(path, number, cell)


def read_recording(path):
    """recording.csv: `time_ns|time_s|datetime,<channel>,...`; ',' or ';'; empty cells are NaN."""
    table = _Table(path, separators=(",", ";"))
    path, header, number = table.path, table.header, table.header_number
    if header[0] not in TIME_COLUMNS:
        raise _error(path, number, 1, f"first column must be one of {', '.join(TIME_COLUMNS)}, got '{header[0]}'")
    names = header[1:]
    for i, name in enumerate(names):
        if not name:
            raise _error(path, number, i + 2, "empty channel name")
        if name in names[:i]:
            raise _error(path, number, i + 2, f"channel '{name}' appears twice")
    width = len(header)
    columns = range(1, width)
    times = np.empty(len(table.lines), dtype=np.int64)
    values = np.empty((len(table.lines), width - 1))
    for row, (number, cells) in enumerate(table.rows(width)):
        times[row] = _time_ns(path, number, header[0], cells[0])
        try:
            values[row] = list(map(float, cells[1:]))
        except ValueError:  # an empty cell (NaN) or an error to locate
            values[row] = _floats(path, number, cells, columns, empty_is_nan=True)
    return Recording(path, times, {name: np.ascontiguousarray(values[:, i]) for i, name in enumerate(names)})


# ---------------------------------------------------------------------------------------------
# Outputs.

def _output_blocks(path, number, header):
    """[(detector name, flag_s1 name, flag_s2 name)] from the header, checked block by block.

    Blocks are found by position (12 columns each after time_ns), never by splitting names on
    '.', since detector names may hold dots.
    """
    if header[0] != "time_ns":
        raise _error(path, number, 1, f"first column must be time_ns, got '{header[0]}'")
    extra = len(header) - 1
    if extra == 0 or extra % COLUMNS_PER_DETECTOR:
        raise _error(path, number, None,
                     f"expected time_ns then blocks of {COLUMNS_PER_DETECTOR} columns per detector, got "
                     f"{extra} columns after time_ns ({extra} is not a positive multiple of {COLUMNS_PER_DETECTOR})")
    blocks = []
    for base in range(1, len(header), COLUMNS_PER_DETECTOR):
        first = header[base]
        if not first.endswith(".residual") or first == ".residual":
            raise _error(path, number, base + 1,
                         f"expected '<detector>.residual' to start detector block {len(blocks) + 1}, got '{first}'")
        name = first[:-len(".residual")]
        prefix = name + "."
        flags = []
        for offset, suffix in enumerate(OUTPUT_SUFFIXES):
            column = header[base + offset]
            if suffix is None:
                if not column.startswith(prefix) or column == prefix:
                    raise _error(path, number, base + offset + 1,
                                 f"expected '{prefix}<flag name>' in detector '{name}', got '{column}'")
                flags.append(column[len(prefix):])
            elif column != prefix + suffix:
                raise _error(path, number, base + offset + 1,
                             f"expected '{prefix}{suffix}' in detector '{name}', got '{column}'")
        if any(b[0] == name for b in blocks):
            raise _error(path, number, base + 1, f"detector '{name}' appears twice")
        blocks.append((name, flags[0], flags[1]))
    return blocks


def read_outputs(path):
    """outputs.csv as `hotfire detect` writes it: time_ns, then 12 columns per detector."""
    table = _Table(path)
    path = table.path
    blocks = _output_blocks(path, table.header_number, table.header)
    width = len(table.header)
    bases = range(1, width, COLUMNS_PER_DETECTOR)
    flag_cols = [b + k for b in bases for k in _FLAG_OFFSETS]
    state_cols = [b + _STATE_OFFSET for b in bases]
    fault_cols = [b + _FAULT_OFFSET for b in bases]
    special = set(flag_cols + state_cols + fault_cols)
    float_cols = [c for c in range(1, width) if c not in special]
    state_codes = {name: code for code, name in enumerate(STATES)}
    fault_codes = {name: code for code, name in enumerate(INPUT_FAULTS)}

    rows = len(table.lines)
    times = np.empty(rows, dtype=np.int64)
    values = np.empty((rows, width))  # column 0 unused: indices stay the file's
    codes = np.empty((rows, width), dtype=np.int8)
    for row, (number, cells) in enumerate(table.rows(width)):
        times[row] = _int64(path, number, 1, cells[0])
        values[row, float_cols] = _floats(path, number, cells, float_cols)
        try:
            codes[row, flag_cols] = [("0", "1").index(cells[c]) for c in flag_cols]
            codes[row, state_cols] = [state_codes[cells[c]] for c in state_cols]
            codes[row, fault_cols] = [fault_codes[cells[c]] for c in fault_cols]
        except (ValueError, KeyError):
            _raise_bad_code(path, number, cells, flag_cols, state_cols, fault_cols)

    detectors = []
    for (name, flag_s1_name, flag_s2_name), base in zip(blocks, bases):
        def column(offset, base=base):
            return np.ascontiguousarray(values[:, base + offset])

        detectors.append(DetectorBlock(
            name=name, flag_s1_name=flag_s1_name, flag_s2_name=flag_s2_name,
            residual=column(0), delta=column(1), s1=column(2), s2=column(3),
            flag_s1=codes[:, base + 4].astype(bool), flag_s2=codes[:, base + 5].astype(bool),
            state=np.ascontiguousarray(codes[:, base + _STATE_OFFSET]),
            input_fault=np.ascontiguousarray(codes[:, base + _FAULT_OFFSET]),
            estimate=column(8), nis=column(9), covariance=column(10),
            delta_at_floor=codes[:, base + _FLOOR_OFFSET].astype(bool)))
    return Outputs(path, times, detectors)


def _raise_bad_code(path, number, cells, flag_cols, state_cols, fault_cols):
    for c in sorted(flag_cols + state_cols + fault_cols):
        cell = cells[c]
        if c in flag_cols and cell not in ("0", "1"):
            raise _error(path, number, c + 1, f"flag '{cell}' is not 0 or 1")
        if c in state_cols and cell not in STATES:
            raise _error(path, number, c + 1, f"'{cell}' is not a detector state ({', '.join(STATES)})")
        if c in fault_cols and cell not in INPUT_FAULTS:
            raise _error(path, number, c + 1, f"'{cell}' is not an input fault ({', '.join(INPUT_FAULTS)})")
    raise AssertionError("no bad cell found")  # unreachable: the caller saw one


# ---------------------------------------------------------------------------------------------
# Labels and episodes: small files with a fixed header.

def _fixed_rows(path, expected_header):
    table = _Table(path)
    header, number = table.header, table.header_number
    if header != list(expected_header):
        column = next((i for i, (a, b) in enumerate(zip(header, expected_header)) if a != b),
                      min(len(header), len(expected_header)))
        raise _error(table.path, number, column + 1,
                     f"expected the header '{','.join(expected_header)}', got '{','.join(header)}'")
    return table.path, table.rows(len(expected_header))


def _interval(path, number, cells, start_col):
    start = _int64(path, number, start_col + 1, cells[start_col])
    end = _int64(path, number, start_col + 2, cells[start_col + 1])
    if end < start:
        raise _error(path, number, start_col + 2, f"end {end} is before start {start}")
    return start, end


def read_labels(path):
    """labels.csv: `start_ns,end_ns,kind,name`, kind "fault" or "commanded_transient"."""
    path, rows = _fixed_rows(path, ("start_ns", "end_ns", "kind", "name"))
    labels = []
    for number, cells in rows:
        start, end = _interval(path, number, cells, 0)
        if cells[2] not in LABEL_KINDS:
            raise _error(path, number, 3, f"kind '{cells[2]}' is not one of {', '.join(LABEL_KINDS)}")
        labels.append(Label(start, end, cells[2], cells[3]))
    return labels


def read_episodes(path):
    """episodes.csv: `detector,direction,flag,start_ns,end_ns`, direction "s1" or "s2"."""
    path, rows = _fixed_rows(path, ("detector", "direction", "flag", "start_ns", "end_ns"))
    episodes = []
    for number, cells in rows:
        if not cells[0]:
            raise _error(path, number, 1, "empty detector name")
        if cells[1] not in DIRECTIONS:
            raise _error(path, number, 2, f"direction '{cells[1]}' is not s1 or s2")
        start, end = _interval(path, number, cells, 3)
        episodes.append(Episode(cells[0], cells[1], cells[2], start, end))
    return episodes
