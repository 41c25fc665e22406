#!/usr/bin/env python3
"""Global-localization table of GMCL and the AMCL-like baseline on the scenario bench's sequences.

Runs gmcl_replay (the nodelet's filter core, offline, faster than real time) on every bag of a bench output
folder, N seeds per sequence and method, and prints a markdown table: success rate (converged = within 0.5 m
for 2 s, within the first 95 % of the sequence, as bench/scenario_bench/metrics.py), median and p90
convergence time, hand-offs more than 0.5 m off, CPU per filter update.

  source install/setup.bash
  global_localization_table.py BENCH_OUT [--runs 30] [--sequences S1-1,S2-2] [--replay PATH]
"""
import argparse
import os
import re
import statistics
import subprocess
import sys

METHODS = {
    "gmcl (SER, optimal, intelligent)": [],
    "amcl_like (all three off)": ["--set", "use_ser=false", "--set", "use_optimal=false", "--set", "use_intelligent=false"],
}
RUN = re.compile(r"^run +\d+ \(seed \d+\): (converged at ([0-9.]+) s|did not converge), hand-off (never|([0-9.]+) s) "
                 r"\(([0-9.]+) m off")
CPU = re.compile(r"([0-9.]+) ms CPU per update")


def percentile(v, q):
    v = sorted(v)
    if not v:
        return float("nan")
    pos = q * (len(v) - 1)
    i = int(pos)
    return v[i] if i + 1 >= len(v) else v[i] + (pos - i) * (v[i + 1] - v[i])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bench_out", help="a bench/run --out folder (seq/*.bag, design/*.yaml)")
    ap.add_argument("--runs", type=int, default=30)
    ap.add_argument("--sequences", default="", help="comma-separated, default: every bag in seq/")
    ap.add_argument("--replay", default="", help="gmcl_replay binary (default: from the workspace's install/)")
    a = ap.parse_args()
    root = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
    replay = a.replay or os.path.join(root, "install", "gmcl_handoff", "lib", "gmcl_handoff", "gmcl_replay")
    seq_dir, design = os.path.join(a.bench_out, "seq"), os.path.join(a.bench_out, "design")
    maps = [f for f in sorted(os.listdir(design)) if f.endswith(".yaml") and not f.endswith(".storeys.yaml")]
    if not os.access(replay, os.X_OK) or not maps:
        sys.exit("need %s (scripts/build.sh) and a map in %s" % (replay, design))
    # The bench's storey: the design map its sequences were simulated on (the one with a pbstream beside it).
    with_pbstream = [m for m in maps if os.path.exists(os.path.join(design, m[:-5] + ".pbstream"))]
    map_yaml = os.path.join(design, (with_pbstream or maps)[0])
    seqs = a.sequences.split(",") if a.sequences else sorted(f[:-4] for f in os.listdir(seq_dir) if f.endswith(".bag"))
    print("| method | sequence | converged | median [s] | p90 [s] | hand-offs > 0.5 m off | CPU / update [ms] |")
    print("|---|---|---|---|---|---|---|")
    for method, extra in METHODS.items():
        for seq in seqs:
            cmd = [replay, "--bag", os.path.join(seq_dir, seq + ".bag"), "--map", map_yaml, "--global",
                   "--until-converged", "--runs", str(a.runs), "--seed", "1"] + extra
            out = subprocess.run(cmd, capture_output=True, text=True)
            if out.returncode != 0:
                sys.exit("%s failed: %s" % (" ".join(cmd), out.stderr.strip()))
            times, wrong, handed, cpu = [], 0, 0, []
            n = 0
            for line in out.stdout.splitlines():
                m = RUN.match(line)
                if m:
                    n += 1
                    if m.group(2) is not None:
                        times.append(float(m.group(2)))
                    if m.group(4) is not None:
                        handed += 1
                        wrong += float(m.group(5)) > 0.5
                c = CPU.search(line)
                if c and line.startswith("summary"):
                    cpu.append(float(c.group(1)))
            print("| %s | %s | %d/%d | %.2f | %.2f | %d of %d | %s |" % (
                method, seq, len(times), n, percentile(times, 0.5), percentile(times, 0.9), wrong, handed,
                "%.1f" % cpu[0] if cpu else "-"), flush=True)


if __name__ == "__main__":
    main()
