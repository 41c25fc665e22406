#!/usr/bin/env python3
"""Benchmark of ogm2pgbm: conversion time (wall and CPU, all threads) and peak memory on the original project's maps, a bundled IFC storey and
synthetic office floors of growing size, with time per million free cells (linear growth = flat column), and how
Cartographer's painter (cartographer_pbstream_to_ros_map's formula, `pbstream_to_ogm --compare`) shows each real
map: visible wall faces painted occupied, free cells inside the building painted free.

usage: benchmark_ogm2pgbm.py [--data ../shared/data] [--work DIR] [--sizes 25:0.01,50:0.01,100:0.01]
                             [--tool OGM2PGBM] [--checker PBSTREAM_TO_OGM] [--repeat N] [-- EXTRA OGM2PGBM ARGS]
"""
import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np


def office_floor(size_m, resolution):
    """A square office floor: outer wall, corridors every 12 m, rooms off them with doors. Returns the grid
    as map_server pixels (free 254, occupied 0, unknown 205 outside) with row 0 at the top."""
    n = int(round(size_m / resolution))
    img = np.full((n, n), 205, np.uint8)
    m = int(round(1.0 / resolution))  # 1 m margin outside
    wall = max(1, int(round(0.2 / resolution)))
    img[m:n - m, m:n - m] = 0
    img[m + wall:n - m - wall, m + wall:n - m - wall] = 254
    pitch = int(round(12.0 / resolution))
    corridor = int(round(2.0 / resolution))
    door = int(round(0.9 / resolution))
    room = int(round(5.0 / resolution))
    for y in range(m + pitch, n - m - pitch // 2, pitch):
        # a wall band with a corridor through its middle: rooms above and below the corridor
        img[y - wall // 2:y + wall - wall // 2, m:n - m] = 0
        img[y + corridor:y + corridor + wall, m:n - m] = 0
        img[y + wall:y + corridor, m + wall:n - m - wall] = 254
        for x in range(m + room, n - m - wall, room):
            img[y - pitch + corridor + wall:y, x:x + wall] = 0  # room partitions
            img[y + corridor:y + pitch, x:x + wall] = 0
        for x in range(m + room // 2, n - m - door, room):
            img[y - wall // 2:y + wall, x:x + door] = 254       # doors into the corridor
            img[y + corridor:y + corridor + wall, x:x + door] = 254
    img[n - m - wall:n - m, :] = np.where(img[n - m - wall:n - m, :] == 205, 205, 0)
    return img


def write_map(img, resolution, stem):
    h, w = img.shape
    with open(stem + ".pgm", "wb") as f:
        f.write(b"P5\n%d %d\n255\n" % (w, h))
        f.write(img.tobytes())
    with open(stem + ".yaml", "w") as f:
        f.write("image: %s.pgm\nresolution: %g\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
                "occupied_thresh: 0.65\nfree_thresh: 0.196\n" % (os.path.basename(stem), resolution))


def run(tool, yaml, out, extra):
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    before, cpu0 = usage.ru_maxrss, usage.ru_utime + usage.ru_stime
    t = time.monotonic()
    p = subprocess.run([tool, yaml, "-o", out, "--quiet", "--no-preview"] + extra, capture_output=True, text=True)
    seconds = time.monotonic() - t
    if p.returncode != 0:
        sys.exit("ogm2pgbm failed on %s:\n%s" % (yaml, p.stderr))
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    peak = usage.ru_maxrss  # max over children so far [KiB]
    cpu = usage.ru_utime + usage.ru_stime - cpu0  # all threads: what a loaded machine does not inflate
    return seconds, peak if peak > before else None, p.stdout, cpu


def render_check(checker, pbstream, yaml, work):
    """(walls occupied %, free free %) of Cartographer's painter against the map, or None when unavailable."""
    if not checker:
        return None
    p = subprocess.run([checker, pbstream, "--out", os.path.join(work, "check"), "--compare", yaml],
                       capture_output=True, text=True)
    line = [l for l in p.stdout.splitlines() if l.startswith("cartographer rendering vs")]
    if p.returncode != 0 or not line:
        sys.exit("pbstream_to_ogm --compare failed on %s:\n%s%s" % (pbstream, p.stdout, p.stderr))
    walls = float(line[0].split(": ")[1].split(" %")[0])
    free = float(line[0].split("occupied (p >= 0.65), ")[1].split(" %")[0])
    return walls, free


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=os.path.join(here, "..", "..", "..", "..", "shared", "data"))
    ap.add_argument("--work", default=None)
    ap.add_argument("--sizes", default="25:0.01,50:0.01,100:0.01",
                    help="synthetic floors as SIZE_M:RESOLUTION, comma separated")
    ap.add_argument("--tool", default="ogm2pgbm", help="path of the ogm2pgbm executable (default: on PATH via rosrun)")
    ap.add_argument("--checker", default=None,
                    help="path of pbstream_to_ogm for the renderer check (default: beside the tool; '' = none)")
    ap.add_argument("--repeat", type=int, default=1,
                    help="conversions per map; the fastest is reported (a shared machine's load only slows runs down)")
    ap.add_argument("extra", nargs="*", help="further ogm2pgbm arguments (after --), e.g. --grid-model insertion")
    a = ap.parse_args()
    tool = a.tool
    if os.path.sep not in tool:
        tool = subprocess.run(["catkin_find", "--libexec", "ogm2pgbm", "ogm2pgbm"], capture_output=True,
                              text=True).stdout.split()[0]
    checker = a.checker
    if checker is None:
        checker = os.path.join(os.path.dirname(tool), "pbstream_to_ogm")
        checker = checker if os.path.exists(checker) else ""
    work = a.work or tempfile.mkdtemp(prefix="ogm2pgbm_bench_")
    os.makedirs(work, exist_ok=True)
    maps = []
    for name in ("OGM_empty", "gazeboMap"):
        yaml = os.path.join(a.data, "ogm", name + ".yaml")
        if os.path.exists(yaml):
            maps.append((name, yaml))
    storey = os.path.join(here, "..", "..", "..", "maps", "AC20-FZK-Haus", "AC20-FZK-Haus_Erdgeschoss.yaml")
    if os.path.exists(storey):
        maps.append(("AC20-FZK-Haus_Erdgeschoss", storey))
    for spec in a.sizes.split(","):
        size, res = spec.split(":")
        name = "office_%sm_%scm" % (size, int(round(float(res) * 100)))
        stem = os.path.join(work, name)
        if not os.path.exists(stem + ".yaml"):
            write_map(office_floor(float(size), float(res)), float(res), stem)
        maps.append((name, stem + ".yaml"))

    print("| map | cells | free cells | time [s] | CPU [s] | peak memory [MiB] | s per million free cells | nodes | "
          "submaps | pbstream [MB] | Cartographer painter: wall faces occupied / free cells free [%] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name, yaml in maps:
        import cv2  # noqa: deferred so --help works without OpenCV
        img = cv2.imread(yaml[:-5] + ".pgm", cv2.IMREAD_UNCHANGED) if name.startswith("office") else None
        out = os.path.join(work, name + ".pbstream")
        seconds, peak, stdout, cpu = min((run(tool, yaml, out, a.extra) for _ in range(max(1, a.repeat))),
                                         key=lambda r: r[0])
        line = [l for l in stdout.splitlines() if l.startswith("ogm2pgbm: wrote")][0]
        nodes = line.split(" submaps, ")[1].split(" nodes")[0]
        submaps = line.split("): ")[1].split(" submaps")[0]
        peak_self = line.split("peak memory ")[1].split(" MiB")[0]
        if img is None:
            img = cv2.imread(os.path.join(os.path.dirname(yaml), name + ".pgm"), cv2.IMREAD_UNCHANGED)
        free = int((img >= 250).sum())
        check = render_check(checker, out, yaml, work) if not name.startswith("office") else None
        print("| %s | %d x %d | %d | %.2f | %.2f | %s | %.3f | %s | %s | %.2f | %s |" % (
            name, img.shape[1], img.shape[0], free, seconds, cpu, peak_self, seconds / (free / 1e6), nodes, submaps,
            os.path.getsize(out) / 1e6, "%.1f / %.1f" % check if check else "-"))
        sys.stdout.flush()


if __name__ == "__main__":
    main()
