#!/usr/bin/env python3
"""Benchmark ifc2ogm: convert every model in a folder, one child process each, and tabulate time (wall and
CPU: on a loaded machine the CPU seconds are the figure to compare), peak memory and mapped floor area.

Usage: .venv/bin/python src/bim_map_server/scripts/benchmark_ifc2ogm.py [--models DIR] [--out DIR]
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

PACKAGE_PYTHON = Path(__file__).resolve().parents[1] / "src"
sys.path.insert(0, str(PACKAGE_PYTHON))
from bim_map_server.ifc2ogm.model import sanitize_id  # noqa: E402

DEFAULT_MODELS = Path("/work/shared/data/ifc")


def convert(model, out_dir):
    """Runs the converter in a child and returns (exit code, wall seconds, CPU seconds, peak RSS MB, stderr)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(PACKAGE_PYTHON)] + [p for p in [env.get("PYTHONPATH")] if p])
    command = [sys.executable, "-m", "bim_map_server.ifc2ogm", str(model), "--out", str(out_dir), "--quiet"]
    start = time.perf_counter()
    with tempfile.TemporaryFile() as errors:
        child = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=errors)
        # wait4 gives this child's own rusage; RUSAGE_CHILDREN would mix in earlier children.
        _, status, usage = os.wait4(child.pid, 0)
        child.returncode = os.waitstatus_to_exitcode(status)
        seconds = time.perf_counter() - start
        errors.seek(0)
        stderr = errors.read().decode("utf-8", "replace")
    cpu = usage.ru_utime + usage.ru_stime
    return child.returncode, seconds, cpu, usage.ru_maxrss / 1024.0, stderr  # ru_maxrss is in KiB on Linux


def free_area(out_dir, stem):
    """Storey count and summed free area from the run's storey index and sidecars."""
    index = yaml.safe_load((out_dir / f"{stem}.storeys.yaml").read_text())
    area = 0.0
    for storey in index["storeys"]:
        sidecar = json.loads((out_dir / storey["semantics"]).read_text(encoding="utf-8"))
        area += sidecar["stats"]["free_area_m2"]
    return len(index["storeys"]), area


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", type=Path, default=DEFAULT_MODELS, help="folder of .ifc files (default %(default)s)")
    parser.add_argument("--out", type=Path, help="keep the maps here (default: a temporary folder, removed)")
    args = parser.parse_args(argv)
    models = sorted(args.models.glob("*.ifc"))
    if not models:
        print(f"benchmark_ifc2ogm: no .ifc files in {args.models}", file=sys.stderr)
        return 2
    root = args.out or Path(tempfile.mkdtemp(prefix="ifc2ogm-bench-"))
    header = (
        f"{'model':<24} {'storeys':>7} {'total s':>8} {'s/storey':>9} {'CPU s':>7} {'CPU s/storey':>12} "
        f"{'peak MB':>8} {'free m²':>9} {'m²/s':>8}"
    )
    print(f"ifc2ogm benchmark, {os.cpu_count()} cores, Python {sys.version.split()[0]}")
    print(header)
    print("-" * len(header))
    failures = 0
    try:
        for model in models:
            from_stem = model.stem
            out_dir = root / from_stem
            code, seconds, cpu, peak_mb, stderr = convert(model, out_dir)
            if code != 0:
                failures += 1
                message = stderr.strip().splitlines()[-1] if stderr.strip() else f"exit {code}"
                print(f"{from_stem:<24} failed: {message}")
                continue
            storeys, area = free_area(out_dir, sanitize_id(from_stem))
            print(
                f"{from_stem:<24} {storeys:>7} {seconds:>8.2f} {seconds / storeys:>9.2f} {cpu:>7.2f} "
                f"{cpu / storeys:>12.2f} {peak_mb:>8.0f} "
                f"{area:>9.1f} {area / seconds:>8.1f}"
            )
    finally:
        if args.out is None:
            shutil.rmtree(root, ignore_errors=True)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
