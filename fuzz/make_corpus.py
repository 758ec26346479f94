#!/usr/bin/env python3
"""Writes the seed corpora of the formats and tenants fuzz targets (docs/fuzzing.md):

    /usr/bin/python3 fuzz/make_corpus.py          # from the repository's top folder

into fuzz/corpus/<target>/: recording_csv, labels_csv, run_config, tenants and batch_validation. Seeds are taken from
the repository's own files (tests/data/, configs/, deploy/tenants.example.json), cut small, plus a few
written here for the dialect corners (';' and decimal commas, quotes, BOM, CRLF, datetime). Output is
deterministic; rerunning rewrites the same bytes (files named crash_* are inputs that crashed a
target once, kept as found, and left alone). It also writes fuzz/<target>.dict, the dictionaries:
for the JSON files every field and enum value of the .proto. journal seeds: make_journal_corpus.py.
"""
import json
import os
import re
import struct
import sys

TOP = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CORPUS = os.path.join(TOP, "fuzz", "corpus")


def read(path: str) -> bytes:
    with open(os.path.join(TOP, path), "rb") as f:
        return f.read()


def head_lines(path: str, lines: int) -> bytes:
    return b"".join(read(path).splitlines(keepends=True)[:lines])


def camel(name: str) -> str:
    head, *rest = name.split("_")
    return head + "".join(part.capitalize() for part in rest)


def proto_dict(path: str, extra=()) -> list:
    """libFuzzer dictionary lines for a JSON mapping of `path`: every field as a quoted key in its
    .proto and lowerCamelCase spellings, every enum value as a quoted string."""
    text = read(path).decode()
    fields = re.findall(r"^\s*(?:repeated |optional )?[A-Za-z0-9_.]+ ([a-z][a-z0-9_]*) = \d+", text, re.M)
    enums = re.findall(r"^\s*([A-Z][A-Z0-9_]*) = \d+;", text, re.M)
    words = []
    for field in fields:
        for spelling in (field, camel(field)):
            words.append(f'"\\"{spelling}\\":"')
    words += [f'"\\"{value}\\""' for value in enums]
    words += list(extra)
    return sorted(set(words))


def csv_seed(text: bytes, flags: int = 0, cuts=()) -> bytes:
    """recording_csv_fuzzer's layout: flags, cut count, cuts as uint16 LE, then the text."""
    return bytes([flags, len(cuts)]) + b"".join(struct.pack("<H", c) for c in cuts) + text


REFERENCE = head_lines("tests/data/reference_run/recording.csv", 8)

RECORDING_CSV = {
    "reference_head": csv_seed(REFERENCE),
    "reference_head_split": csv_seed(REFERENCE, flags=0x08, cuts=(1, 17, 40, 41, 200)),
    "reference_head_short_lines": csv_seed(REFERENCE, flags=0x03),
    "semicolon_decimal_comma": csv_seed(b"time_s;a;b\n0,5;0.054711;1,25\n1.5;-2;1e-3\n", cuts=(3, 12)),
    "quoted_bom_crlf": csv_seed(b'\xef\xbb\xbf"datetime";"p ""in""";"q\n(bar)"\r\n'
                                b'2024-01-15 10:00:00Z;1,5;"2"\r\n2024-01-15T10:00:01+01:00;;nan\r\n',
                                flags=0x18, cuts=(1, 2, 30, 31)),
    "datetime_local": csv_seed(b"datetime,a\n2024-10-27 01:30:00,1\n2024-10-27 02:30:00,2\n", flags=0x04),
    "time_ns_empty_lines": csv_seed(b"time_ns,x\n\n1,1\n\r\n2,\n3,inf\n4,-0\n", cuts=(10,)),
    "header_only": csv_seed(b"time_ns,a,b\n"),
    "bad_not_increasing": csv_seed(b"time_ns,a\n5,1\n5,2\n", cuts=(12,)),
    "bad_ragged": csv_seed(b"time_ns,a,b\n1,2\n"),
}

LABELS_CSV = {
    "reference": read("tests/data/reference_run/labels.csv"),
    "crlf_nuisance_empty_name": b"start_ns,end_ns,kind,name\r\n5,5,nuisance,\r\n\r\n0,10,fault, leak \r\n",
    "bad_end_before_start": b"start_ns,end_ns,kind,name\n10,5,fault,x\n",
    "bad_kind": b"start_ns,end_ns,kind,name\n1,2,glitch,x\n",
}

# The every-kind configuration with its CUSUM thresholds given as a factor: calibrating lambda from
# target_false_alarms_per_hour solves Markov chains (core/run_length.h, about 1 s under the
# sanitizers), which would slow the whole run down to it; the fuzzer still reaches that key from
# the dictionary.
EVERY_KIND = read("tests/data/reference_run/every_kind.json").replace(b'"target_false_alarms_per_hour": 1', b'"threshold_factor": 5')
assert b"target_false_alarms_per_hour" not in EVERY_KIND

RUN_CONFIG = {os.path.basename(p).removesuffix(".json") + ("_" + os.path.basename(os.path.dirname(p))
              if "/" in p.removeprefix("configs/") else ""): read(p)
              for p in ["configs/reference_run.json", "configs/water_circuit.json",
                        "configs/paper/baselines.json", "configs/paper/ekf_std_tdet1.json",
                        "configs/paper/rls_max_lambda7.json", "configs/skab/calibrated.json",
                        "configs/skab/rolling.json"]}
RUN_CONFIG["every_kind_threshold_factor"] = EVERY_KIND
RUN_CONFIG["auto_template"] = (b'{"channels":[{"name":"p_in","role":"CHANNEL_ROLE_INLET_PRESSURE"}],'
                               b'"detectors":[{"delta":{"t_det":"auto","theta":"auto"}}]}')

TENANTS = {
    "example": read("deploy/tenants.example.json"),
    "empty": b"{}",
    "bad_uppercase_hash": b'{"tenants":[{"name":"a","tokens":[{"sha256":"' + b"A" * 64 + b'","role":"ROLE_VIEWER"}]}]}',
    "quotas_above_caps": b'{"tenants":[{"name":"big","quotas":{"maxOpenSessions":100000,'
                         b'"maxSamplesPerSecond":1e12,"burstS":"Infinity","maxDetectorsPerSession":7}}]}',
}

# batch_validation_fuzzer's layout: the session (a byte: an index into BATCH_SESSIONS, which
# this script writes to fuzz/batch_validation_sessions.txt for fuzz/CMakeLists.txt to compile in),
# its max_batch_samples (a byte), then a v1::StreamRequest in protobuf's binary form, written here
# by hand (field numbers of proto/hotfire/v1/session_service.proto: StreamRequest.batch = 2;
# SampleBatch first_sequence = 1, t_ns = 2 packed, columns = 3; Column channel = 1, values = 2
# packed doubles).
def varint(value: int) -> bytes:
    value &= (1 << 64) - 1  # negative int64 as protobuf writes it: ten bytes
    out = bytearray()
    while True:
        byte = value & 0x7F
        value >>= 7
        if value:
            out.append(byte | 0x80)
        else:
            out.append(byte)
            return bytes(out)


def field(number: int, payload: bytes) -> bytes:  # length-delimited
    return varint(number << 3 | 2) + varint(len(payload)) + payload


def sample_batch(first_sequence: int, t_ns: list, columns: list) -> bytes:
    body = varint(1 << 3) + varint(first_sequence) if first_sequence else b""
    if t_ns:
        body += field(2, b"".join(varint(t) for t in t_ns))
    for name, values in columns:
        column = field(1, name.encode()) if name else b""
        if values:
            column += field(2, b"".join(struct.pack("<d", v) for v in values))
        body += field(3, column)
    return field(2, body)  # StreamRequest.batch


# The sessions the fuzzer validates against, in index order (a configuration's windows must stay
# within the fuzzer's 10 000 samples).
BATCH_SESSIONS = ["configs/reference_run.json", "tests/data/reference_run/every_kind.json",
                  "configs/paper/ekf_std_tdet1.json", "configs/paper/rls_max_theta10.json",
                  "configs/skab/hotfire.json"]


def batch_seed(config_path: str, frame: bytes, max_batch_samples: int = 0) -> bytes:
    return bytes([BATCH_SESSIONS.index(config_path), max_batch_samples]) + frame


def reference_rows(count: int):
    """The reference recording's first rows: times and {channel: values}."""
    lines = read("tests/data/reference_run/recording.csv").decode().splitlines()
    header = lines[0].split(",")
    rows = [[float(x) for x in line.split(",")] for line in lines[1:count + 1]]
    return [int(r[0]) for r in rows], {name: [r[i] for r in rows] for i, name in enumerate(header) if i}


def channels_of(config: bytes) -> list:
    return [c["name"] for c in json.loads(config)["channels"]]


REFERENCE = "configs/reference_run.json"
REFERENCE_CONFIG = read(REFERENCE)
T_NS, VALUES = reference_rows(8)
REFERENCE_COLUMNS = [(name, VALUES[name]) for name in channels_of(REFERENCE_CONFIG)]


def config_batch(config_path: str, rows: int = 8) -> bytes:
    """A well-formed batch for any configuration: the reference's values where the channel is
    one of the reference's, a ramp otherwise, at the configuration's sample period."""
    config = read(config_path)
    period = round(1e9 / json.loads(config)["sample_rate_hz"])
    columns = [(name, VALUES[name][:rows] if name in VALUES else [0.5 + i for i in range(rows)])
               for name in channels_of(config)]
    return sample_batch(0, [i * period for i in range(rows)], columns)


BATCH_VALIDATION = {
    "reference_accepted": batch_seed(REFERENCE, sample_batch(0, T_NS, REFERENCE_COLUMNS)),
    "reference_columns_shuffled": batch_seed(REFERENCE, sample_batch(8, T_NS, REFERENCE_COLUMNS[::-1])),
    "reference_too_large": batch_seed(REFERENCE, sample_batch(0, T_NS, REFERENCE_COLUMNS), max_batch_samples=4),
    "reference_empty": batch_seed(REFERENCE, sample_batch(0, [], [(n, []) for n, _ in REFERENCE_COLUMNS])),
    "reference_unknown_channel": batch_seed(REFERENCE,
                                            sample_batch(0, T_NS, REFERENCE_COLUMNS + [("vibration", VALUES["q"])])),
    "reference_duplicate": batch_seed(REFERENCE, sample_batch(0, T_NS, REFERENCE_COLUMNS + REFERENCE_COLUMNS[:1])),
    "reference_ragged": batch_seed(REFERENCE, sample_batch(0, T_NS, REFERENCE_COLUMNS[:-1] +
                                                            [(REFERENCE_COLUMNS[-1][0], VALUES["t_out"][:7])])),
    "reference_missing": batch_seed(REFERENCE, sample_batch(0, T_NS, REFERENCE_COLUMNS[1:])),
    "reference_nan_and_time_back": batch_seed(REFERENCE, sample_batch(
        0, [0, 1000000, 500000, -9223372036854775808, 9223372036854775807, 2000000, 2000000, 3000000],
        [(n, [float("nan"), float("inf"), -0.0, 1e308] + v[4:]) for n, v in REFERENCE_COLUMNS])),
}
BATCH_VALIDATION.update({path.removeprefix("configs/").removeprefix("tests/data/reference_run/").removesuffix(".json")
                         .replace("/", "_") + "_accepted": batch_seed(path, config_batch(path))
                         for path in BATCH_SESSIONS[1:]})
BATCH_VALIDATION["rls_max_theta10_past_its_window"] = batch_seed("configs/paper/rls_max_theta10.json",
                                                                 config_batch("configs/paper/rls_max_theta10.json", 40))

JSON_EXTRA = ['"{"', '"}"', '"["', '"]"', '","', '":"', '"true"', '"false"', '"null"', '"NaN"', '"Infinity"',
              '"-Infinity"', '"1e308"', '"-0"', '"\\"auto\\""', '"\\"9223372036854775807\\""']
DICTIONARIES = {
    "recording_csv": ['","', '";"', '"\\x0d\\x0a"', '"\\x0a"', '"\\x22"', '"\\x22\\x22"', '"\\xef\\xbb\\xbf"',
                      '"time_ns"', '"time_s"', '"datetime"', '"nan"', '"inf"', '"-inf"', '"1e308"', '"-0"', '"0,5"',
                      '"9223372036854775807"', '"-9223372036854775808"', '"2024-10-27 02:30:00"', '"T"', '"Z"',
                      '"+02:00"', '"-23:59"', '".000000001"'],
    "labels_csv": ['"start_ns,end_ns,kind,name"', '"fault"', '"commanded_transient"', '"nuisance"', '","',
                   '"\\x0d\\x0a"', '"9223372036854775807"', '"-9223372036854775808"'],
    "run_config": proto_dict("proto/hotfire/v1/run_config.proto", JSON_EXTRA),
    "tenants": proto_dict("proto/hotfire/v1/tenants.proto", JSON_EXTRA),
    # The stream's frame is binary: the channel names the seeds' configurations use, as they
    # appear inside a Column (field 1, length, name), and the tags of the batch's fields.
    "batch_validation": sorted({'"' + "".join(f"\\x{b:02x}" for b in field(1, name.encode())) + '"'
                                for path in BATCH_SESSIONS for name in channels_of(read(path))} |
                               {'"\\x12"', '"\\x1a"', '"\\x08"', '"\\x0a"', '"\\x00\\x00\\x00\\x00\\x00\\x00\\xf8\\x7f"'}),
}

CORPORA = {"recording_csv": RECORDING_CSV, "labels_csv": LABELS_CSV, "run_config": RUN_CONFIG, "tenants": TENANTS,
           "batch_validation": BATCH_VALIDATION}


def main() -> int:
    for target, seeds in CORPORA.items():
        folder = os.path.join(CORPUS, target)
        os.makedirs(folder, exist_ok=True)
        for name, data in sorted(seeds.items()):
            with open(os.path.join(folder, name), "wb") as f:
                f.write(data)
    with open(os.path.join(TOP, "fuzz", "batch_validation_sessions.txt"), "w") as f:
        f.write("".join(path + "\n" for path in BATCH_SESSIONS))
    for target, words in DICTIONARIES.items():
        with open(os.path.join(TOP, "fuzz", target + ".dict"), "w") as f:
            f.write(f"# libFuzzer dictionary of {target}_fuzzer, written by make_corpus.py\n")
            f.write("".join(word + "\n" for word in words))
    return 0


if __name__ == "__main__":
    sys.exit(main())
