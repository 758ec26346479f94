#!/usr/bin/env python3
"""Writes the seed corpora of the formats and tenants fuzz targets (docs/fuzzing.md):

    /usr/bin/python3 fuzz/make_corpus.py          # from the repository's top folder

into fuzz/corpus/<target>/: recording_csv, labels_csv, run_config and tenants. Seeds are taken from
the repository's own files (tests/data/, configs/, deploy/tenants.example.json), cut small, plus a few
written here for the dialect corners (';' and decimal commas, quotes, BOM, CRLF, datetime). Output is
deterministic; rerunning rewrites the same bytes (files named crash_* are inputs that crashed a
target once, kept as found, and left alone). It also writes fuzz/<target>.dict, the dictionaries:
for the JSON files every field and enum value of the .proto. journal seeds: make_journal_corpus.py.
"""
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
}

CORPORA = {"recording_csv": RECORDING_CSV, "labels_csv": LABELS_CSV, "run_config": RUN_CONFIG, "tenants": TENANTS}


def main() -> int:
    for target, seeds in CORPORA.items():
        folder = os.path.join(CORPUS, target)
        os.makedirs(folder, exist_ok=True)
        for name, data in sorted(seeds.items()):
            with open(os.path.join(folder, name), "wb") as f:
                f.write(data)
    for target, words in DICTIONARIES.items():
        with open(os.path.join(TOP, "fuzz", target + ".dict"), "w") as f:
            f.write(f"# libFuzzer dictionary of {target}_fuzzer, written by make_corpus.py\n")
            f.write("".join(word + "\n" for word in words))
    return 0


if __name__ == "__main__":
    sys.exit(main())
