#!/usr/bin/env python3
"""Writes the seed corpus of journal_decode_fuzzer: a few tiny session logs, good and bad.

    python3 fuzz/make_journal_corpus.py fuzz/corpus/journal

The format (docs/durability.md) is encoded here independently of the C++ code, with a bitwise
CRC-32C, so the seeds also cross-check the decoder: tests/journal/seed_corpus_test.cc decodes
every file and compares it with SEEDS below. Output is deterministic; rerunning rewrites the
same bytes.
"""
import os
import struct
import sys

HEADER = b"HFLOG\x00\x00\x01"
MAX_RECORD_BYTES = 64 << 20


def crc32c(data: bytes) -> int:
    r = 0xFFFFFFFF
    for byte in data:
        r ^= byte
        for _ in range(8):
            r = (r >> 1) ^ 0x82F63B78 if r & 1 else r >> 1
    return r ^ 0xFFFFFFFF


def mask(crc: int) -> int:
    return ((((crc >> 15) | (crc << 17)) & 0xFFFFFFFF) + 0xA282EAD8) & 0xFFFFFFFF


def frame(payload: bytes) -> bytes:
    length = struct.pack("<I", len(payload))
    return length + struct.pack("<I", mask(crc32c(length + payload))) + payload


def log(*payloads: bytes) -> bytes:
    return HEADER + b"".join(frame(p) for p in payloads)


assert crc32c(b"123456789") == 0xE3069283

THREE = (b"", b"hello", bytes(range(256)))
_damaged = bytearray(log(b"abc"))
_damaged[-1] ^= 0x01

SEEDS = {
    "empty": b"",
    "header_only": HEADER,
    "torn_header": HEADER[:5],
    "one_record": log(b"abc"),
    "three_records": log(*THREE),
    "torn_tail": log(*THREE) + frame(b"four")[:10],
    "torn_frame_header": log(b"abc") + frame(b"x")[:5],
    "checksum_mismatch": bytes(_damaged),
    "zero_tail": log(b"abc") + bytes(64),
    "length_above_limit": log(b"abc") + struct.pack("<I", MAX_RECORD_BYTES + 1) + bytes(8),
    "other_version": b"HFLOG\x00\x00\x02" + frame(b"abc"),
    "not_a_log": b"HELLO, WORLD",
}


def main() -> int:
    if len(sys.argv) != 2:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    for name, data in SEEDS.items():
        with open(os.path.join(out, name), "wb") as f:
            f.write(data)
    print(f"{len(SEEDS)} seeds in {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
