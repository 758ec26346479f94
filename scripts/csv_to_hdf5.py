#!/usr/bin/python3
"""Converts a CSV recording (hotfire detect's format) into an HDF5 recording of layout (a).

    /usr/bin/python3 scripts/csv_to_hdf5.py run.csv run.h5 [--group /acq/run1] [--compression gzip]

The HDF5 file holds, in the group (the root by default), one 1-D dataset per CSV column named as
in the header: `time_ns` (int64 nanoseconds) and a float64 dataset per channel, in the CSV's
column order (the group tracks creation order). A `time_s` column is converted to `time_ns`
exactly (its decimal digits, as `hotfire detect` reads them), so both files give the same
samples bit for bit: `hotfire detect --recording run.h5` reads what `--recording run.csv` reads
(docs/recordings.md). Empty cells and "nan" are NaN.

Rows are read and written in blocks (--block_rows), so memory stays bounded whatever the CSV's
size. The output is written beside OUT and renamed into place: a failed conversion leaves no
partial file. Errors name the file, line and column, and exit 1.

Needs Debian's python3-h5py and python3-numpy (scripts/install-deps.sh).
"""

import argparse
import os
import sys
from decimal import Decimal, InvalidOperation

import h5py
import numpy as np

NS_PER_S = 10**9


class ConversionError(Exception):
    pass


def parse_time_ns(cell, kind, where):
    """An integer (time_ns) or a decimal number of seconds (time_s) as integer nanoseconds."""
    try:
        # Python also takes "+1", "1_000" and spaces, which hotfire detect refuses.
        if not cell or cell[0] == "+" or set(cell) - set("0123456789-.eE"):
            raise ValueError
        if kind == "time_ns":
            return int(cell, 10)
        ns = Decimal(cell) * NS_PER_S
        if not ns.is_finite():
            raise InvalidOperation
        # Up to 9 decimals are exact; more are rounded to the nearest ns (half to even).
        return int(ns.to_integral_value())
    except (ValueError, InvalidOperation):
        unit = "an integer number of nanoseconds" if kind == "time_ns" else "a number of seconds"
        raise ConversionError("%s: %r is not %s" % (where, cell[:40], unit)) from None


def parse_value(cell, where):
    if cell == "" or cell.lower() == "nan":
        return float("nan")
    try:
        if cell[0] == "+" or "_" in cell or cell != cell.strip():
            raise ValueError
        value = float(cell)
    except ValueError:
        raise ConversionError("%s: %r is not a number" % (where, cell[:40])) from None
    if np.isinf(value) and "inf" not in cell.lower():  # "1e999": refused, as hotfire detect does
        raise ConversionError("%s: %r is out of a double's range" % (where, cell[:40]))
    return value


def read_header(line, source):
    separator = ";" if ";" in line else ","
    names = [name.strip() for name in line.rstrip("\r\n").split(separator)]
    if names[0] not in ("time_ns", "time_s"):
        raise ConversionError("%s:1:1: first column must be time_ns or time_s, got %r (datetime times: "
                              "convert them to time_ns first)" % (source, names[0][:40]))
    for column, name in enumerate(names, 1):
        if not name:
            raise ConversionError("%s:1:%d: empty column name" % (source, column))
        if names.index(name) != column - 1:
            raise ConversionError("%s:1:%d: duplicate column name %r" % (source, column, name))
    return separator, names


class Writer:
    """Appends blocks of rows to resizable datasets of one group."""

    def __init__(self, group, names, compression):
        chunk = (1 << 16,)
        options = {"compression": compression} if compression else {}
        self.datasets = [group.create_dataset("time_ns", shape=(0,), maxshape=(None,), dtype="<i8",
                                              chunks=chunk, **options)]
        for name in names[1:]:
            self.datasets.append(group.create_dataset(name, shape=(0,), maxshape=(None,), dtype="<f8",
                                                      chunks=chunk, **options))
        self.rows = 0

    def append(self, columns):
        count = len(columns[0])
        for dataset, values in zip(self.datasets, columns):
            dataset.resize((self.rows + count,))
            dataset[self.rows:] = values
        self.rows += count


def convert(source, out, group_path, compression, block_rows):
    with open(source, newline="") as f:
        header = f.readline()
        if not header:
            raise ConversionError("%s:1:1: empty file: expected a header line" % source)
        separator, names = read_header(header, source)
        kind = names[0]
        temporary = "%s.tmp-%d" % (out, os.getpid())
        try:
            with h5py.File(temporary, "w", track_order=True) as h5:
                group = h5 if group_path == "/" else h5.create_group(group_path, track_order=True)
                writer = Writer(group, names, compression)
                times = []
                values = [[] for _ in names[1:]]
                previous = None
                for number, line in enumerate(f, 2):
                    line = line.rstrip("\r\n")
                    if not line:
                        continue
                    cells = line.split(separator)
                    if len(cells) != len(names):
                        raise ConversionError("%s:%d: %d fields, the header has %d" % (
                            source, number, len(cells), len(names)))
                    t = parse_time_ns(cells[0].strip(), kind, "%s:%d:1" % (source, number))
                    if previous is not None and t <= previous:
                        raise ConversionError("%s:%d:1: time %d ns is not after the previous sample's (%d ns)" % (
                            source, number, t, previous))
                    if not -2**63 <= t < 2**63:
                        raise ConversionError("%s:%d:1: time %d ns is out of int64's range" % (source, number, t))
                    previous = t
                    times.append(t)
                    for c, cell in enumerate(cells[1:]):
                        values[c].append(parse_value(cell.strip(), "%s:%d:%d" % (source, number, c + 2)))
                    if len(times) >= block_rows:
                        writer.append([np.array(times, dtype=np.int64)] + [np.array(v) for v in values])
                        times, values = [], [[] for _ in names[1:]]
                writer.append([np.array(times, dtype=np.int64)] + [np.array(v, dtype=np.float64) for v in values])
            os.replace(temporary, out)
        finally:
            if os.path.exists(temporary):
                os.remove(temporary)
    return writer.rows, len(names) - 1


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("csv", help="the CSV recording (header first: time_ns or time_s, then the channels)")
    parser.add_argument("out", help="the HDF5 file to write (.h5)")
    parser.add_argument("--group", default="/", help="the group to write the datasets in (default /)")
    parser.add_argument("--compression", choices=["gzip"], default=None,
                        help="compress the datasets (deflate, which every HDF5 reader has)")
    parser.add_argument("--block_rows", type=int, default=1 << 16, help="rows held in memory at once")
    args = parser.parse_args(argv)
    if not args.group.startswith("/"):
        parser.error("--group must start with '/', got %r" % args.group)
    if args.block_rows < 1:
        parser.error("--block_rows must be >= 1")
    try:
        rows, channels = convert(args.csv, args.out, args.group, args.compression, args.block_rows)
    except (ConversionError, OSError) as e:
        print("csv_to_hdf5: %s" % e, file=sys.stderr)
        return 1
    where = args.out if args.group == "/" else "%s:%s" % (args.out, args.group)
    print("csv_to_hdf5: %s: %d rows, %d channels" % (where, rows, channels))
    return 0


if __name__ == "__main__":
    sys.exit(main())
