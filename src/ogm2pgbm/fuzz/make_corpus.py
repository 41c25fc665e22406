#!/usr/bin/env python3
"""Writes the seed corpus of fuzz_pbstream_reader (see the harness for the two input modes).

    make_corpus.py OURS.pbstream [OURS2.pbstream ...] --cartographer REAL.pbstream --out DIR

Each of our (small) files becomes two seeds: as is (mode byte 0) and as inflated records (mode byte 1).
The committed seeds were made from two tiny maps of a 2 x 1.5 m room (44 x 32 cells at 0.05 m, one wall stub):

    ogm2pgbm tiny.yaml -o tiny.pbstream --beams 24 --spacing 0.5 --scans-per-submap 2 --range-max 4 --no-preview
    ogm2pgbm tiny.yaml -o tiny_four_submaps.pbstream --beams 16 --spacing 0.3 --scans-per-submap 1 --range-max 3 --no-preview
    make_corpus.py tiny.pbstream tiny_four_submaps.pbstream \
        --cartographer ../shared/data/pbstream/ogm2pgbm_empty_office.pbstream --out src/ogm2pgbm/fuzz/corpus

From the real Cartographer file only a few small records are taken (its builder options, a node, odometry
and trajectory data), appended to the first of our files, so the seeds carry Cartographer-written messages
without its 3 MB.
"""
import argparse
import os
import struct
import zlib

MAGIC = bytes.fromhex("db01f55b7b1f1d7b")


def records(path):
    data = open(path, "rb").read()
    assert data[:8] == MAGIC, path
    out, at = [], 8
    while at < len(data):
        (size,) = struct.unpack_from("<Q", data, at)
        at += 8
        out.append(zlib.decompress(data[at:at + size], 31))
        at += size
    return data, out


def as_records_input(payloads):
    return b"\x01" + b"".join(struct.pack("<I", len(p)) + p for p in payloads)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("ours", nargs="+")
    ap.add_argument("--cartographer", required=True)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    for path in a.ours:
        stem = os.path.splitext(os.path.basename(path))[0]
        raw, payloads = records(path)
        open(os.path.join(a.out, stem + ".raw"), "wb").write(b"\x00" + raw)
        open(os.path.join(a.out, stem + ".records"), "wb").write(as_records_input(payloads))
    _, real = records(a.cartographer)
    by_field = {}
    for p in real[1:]:
        by_field.setdefault(p[0] >> 3, []).append(p)
    _, first = records(a.ours[0])
    # Header and pose graph of ours, then Cartographer's builder options, our submaps and nodes, and a
    # Cartographer node (not in our pose graph: the validator's business), odometry and trajectory data.
    mixed = first[:2] + [by_field[2][0]] + first[3:] + [min(by_field[4], key=len)] + by_field[7][:2] + by_field[5][:1]
    open(os.path.join(a.out, "with_cartographer_records.records"), "wb").write(as_records_input(mixed))


if __name__ == "__main__":
    main()
