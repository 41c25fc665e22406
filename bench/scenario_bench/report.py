"""runs.csv (every run) and results.md (the paper's Table 1, global localization, the sequences' costs)."""
from __future__ import annotations

import csv
import math

import numpy as np

from .evaluate import RunRow


def write_runs_csv(rows: list[RunRow], path: str) -> None:
    fields = list(RunRow("", "", "", 0).as_dict())
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        for r in rows:
            d = r.as_dict()
            w.writerow({k: (f"{v:.4f}" if isinstance(v, float) and not math.isnan(v) else ("" if isinstance(v, float) else v))
                        for k, v in d.items()})


def _fmt(v, digits=2):
    return "–" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{digits}f}"


def _cell_tracking(rows: list[RunRow]) -> str:
    ok = [r for r in rows if r.status == "ok" and not math.isnan(r.rmse_trans_cm)]
    if not rows:
        return ""
    if not ok:
        return "failed"
    t = np.mean([r.rmse_trans_cm for r in ok])
    a = np.mean([r.rmse_rot_deg for r in ok])
    cell = f"{t:.2f} / {a:.2f}"
    if len(ok) < len(rows):
        cell += f" ({len(rows) - len(ok)}/{len(rows)} failed)"
    return cell


def _cell_std(rows: list[RunRow]) -> str:
    ok = [r for r in rows if r.status == "ok" and not math.isnan(r.rmse_trans_cm)]
    if len(ok) < 2:
        return ""
    return f"±{np.std([r.rmse_trans_cm for r in ok]):.2f} / ±{np.std([r.rmse_rot_deg for r in ok]):.2f}"


def _cell_global(rows: list[RunRow]) -> str:
    if not rows:
        return ""
    good = [r for r in rows if r.status == "ok" and r.converged == "yes"]
    n = len(rows)
    if not good:
        return f"failed (0/{n})"
    ts = [r.convergence_time_s for r in good]
    s = f"{np.mean(ts):.1f} s"
    if len(ts) > 1:
        s += f" ±{np.std(ts):.1f}"
    return s + f" ({len(good)}/{n})"


def write_results(path: str, ctx: dict, rows: list[RunRow], methods: list, sequences: dict, skipped: dict,
                  plots: dict) -> None:
    names = list(sequences)
    by = {}
    for r in rows:
        by.setdefault((r.method, r.sequence), []).append(r)
    L = []
    L.append(f"# Scenario bench results: {ctx['model']} / {ctx['storey']}")
    L.append("")
    L.append(f"`{ctx['command']}`")
    L.append("")
    L.append(f"Seed {ctx['seed']}, {ctx['duration']:.0f} s per sequence, playback rate {ctx['rate']}, "
             f"runs per sequence: {ctx['runs']} for stochastic methods, 1 for deterministic ones. Metric definitions: "
             "bench/README.md (APE without alignment; converged = within 0.5 m for 2 s; global localization "
             "fails when not converged within the first 95 % of the sequence).")
    L.append("")
    L.append("## Pose tracking: translational RMSE [cm] / rotational RMSE [deg]")
    L.append("")
    L.append("Tracking methods start at the true initial pose; global methods are scored after convergence. "
             "Means over successful runs.")
    L.append("")
    L.append("| method | kind | " + " | ".join(names) + " |")
    L.append("|---|---|" + "---|" * len(names))
    for m in methods:
        if m.name in skipped:
            continue
        L.append(f"| {m.name} | {m.kind} | " + " | ".join(_cell_tracking(by.get((m.name, s), [])) for s in names) + " |")
    stoch = [m for m in methods if m.stochastic and m.name not in skipped]
    if stoch and ctx["runs"] > 1:
        L.append("")
        L.append("Spread over runs (std of the per-run RMSE, cm / deg):")
        L.append("")
        L.append("| method | " + " | ".join(names) + " |")
        L.append("|---|" + "---|" * len(names))
        for m in stoch:
            L.append(f"| {m.name} | " + " | ".join(_cell_std(by.get((m.name, s), [])) for s in names) + " |")
    glob = [m for m in methods if m.kind == "global" and m.name not in skipped]
    L.append("")
    L.append("## Global localization: convergence time (mean ± std over successful runs) and successes")
    L.append("")
    if glob:
        L.append("| method | " + " | ".join(names) + " |")
        L.append("|---|" + "---|" * len(names))
        for m in glob:
            L.append(f"| {m.name} | " + " | ".join(_cell_global(by.get((m.name, s), [])) for s in names) + " |")
    else:
        L.append("No global-localization method ran" + (" (see the skipped methods below)." if skipped else "."))
    if skipped:
        L.append("")
        L.append("## Skipped methods")
        L.append("")
        for name, why in skipped.items():
            L.append(f"- **{name}**: skipped: {why}")
    failed = [r for r in rows if r.status != "ok"]
    L.append("")
    L.append(f"## Failed runs: {len(failed)} of {len(rows)}")
    if failed:
        L.append("")
        for r in failed[:30]:
            L.append(f"- {r.method} {r.sequence} run {r.run}: {r.reason}")
        if len(failed) > 30:
            L.append(f"- ... {len(failed) - 30} more in runs.csv")
    L.append("")
    L.append("## Sequences and cost")
    L.append("")
    L.append("| sequence | world | people | bag [MB] | simulated [s] | simulation wall [s] | speed [sim s / wall s] "
             "| evaluation wall [s] | bench wall [s] | route [m] | mean / max speed [m/s] | odometry drift at end [m] |")
    L.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
    total_mb = total_wall = 0.0
    speeds = []
    for s, seq in sequences.items():
        sm = seq.summary
        ev = sum(r.wall_s for r in rows if r.sequence == s and not math.isnan(r.wall_s))
        sim_wall = 0.0 if seq.reused else float(sm.get("call_wall_s", sm.get("wall_s", 0.0)))
        wall = sim_wall + ev
        total_mb += sm["bag_bytes"] / 1e6
        total_wall += wall
        speeds.append(sm["speed"])
        L.append(f"| {s} | {seq.world} | {sm.get('people', 0)} | {sm['bag_bytes'] / 1e6:.1f} | {sm['duration_s']:.0f} | "
                 f"{sm['wall_s']:.2f}{' (reused)' if seq.reused else ''} | {sm['speed']:.0f} | {ev:.1f} | {wall:.1f} | "
                 f"{sm.get('route_length_m', 0):.0f} | {sm.get('route_mean_speed', 0):.2f} / {sm.get('route_max_speed', 0):.2f} | "
                 f"{sm.get('odom_end_error_m', float('nan')):.2f} |")
    L.append("")
    L.append(f"Bags: {total_mb:.0f} MB in total; simulation {np.mean(speeds):.0f}x real time on average "
             f"(C++ ray casting of 1081 beams at 40 Hz, one thread); bench wall time {total_wall:.0f} s for the "
             f"sequences above plus {ctx['setup_s']:.0f} s for the conversion and scenario generation.")
    if plots:
        L.append("")
        L.append("## Plots")
        L.append("")
        for title, rel in plots.items():
            L.append(f"![{title}]({rel})")
            L.append("")
    with open(path, "w") as f:
        f.write("\n".join(L).rstrip() + "\n")
