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


def _mean(rows, attr):
    v = [getattr(r, attr) for r in rows if not math.isnan(getattr(r, attr))]
    return float(np.mean(v)) if v else math.nan


def _cell_beyond(rows: list[RunRow]) -> str:
    ok = [r for r in rows if r.status == "ok" and not math.isnan(r.rmse_trans_cm)]
    if not ok:
        return ""
    inside = _mean(ok, "inside_95")
    return (f"{_mean(ok, 'p95_trans_cm'):.1f} | {_mean(ok, 'max_trans_cm'):.1f} | {_mean(ok, 'over_10cm_s'):.1f} | "
            f"{_mean(ok, 'over_20cm_s'):.1f} | " + ("–" if math.isnan(inside) else f"{100 * inside:.0f} %") +
            f" | {_fmt(_mean(ok, 'confidently_wrong_s'), 1)}")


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
    L.append(f"World model {ctx.get('world_model', 'raster')}, LiDAR model {ctx.get('sensor', 'ideal')}, runner "
             f"{ctx.get('runner', 'ros')}.")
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
    L.append("")
    L.append("## Beyond RMSE: p95 / max error [cm], seconds more than 10 / 20 cm off, covariance honesty")
    L.append("")
    L.append("Means over runs. Inside 95 %: share of estimates whose error lies inside the reported 95 % ellipse "
             "(honest: 90-98 %); confidently wrong: seconds more than 10 cm off while the reported sigma is below 2 cm.")
    L.append("")
    L.append("| method | sequence | p95 [cm] | max [cm] | s > 10 cm | s > 20 cm | inside 95 % | confidently wrong [s] |")
    L.append("|---|---|---|---|---|---|---|---|")
    for m in methods:
        if m.name in skipped or m.kind == "offline":
            continue
        for s_ in names:
            cell = _cell_beyond(by.get((m.name, s_), []))
            if cell:
                L.append(f"| {m.name} | {s_} | {cell} |")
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


SCENARIOS = ("S1", "S2", "S3")


def _pool(rows: list[RunRow]) -> dict:
    """Pooled figures over runs: RMSE over all estimates (from each run's RMSE and estimate count), the means
    of the per-run p95 and seconds, the worst max, the estimate-weighted honesty."""
    ok = [r for r in rows if r.status == "ok" and not math.isnan(r.rmse_trans_cm) and r.estimates > 0]
    if not ok:
        return {}
    n = np.array([r.estimates for r in ok], float)
    w = n / n.sum()
    inside = [(r.inside_95, r.estimates) for r in ok if not math.isnan(r.inside_95)]
    return {
        "runs": len(rows), "ok": len(ok),
        "rmse_t": math.sqrt(float(np.sum(w * np.array([r.rmse_trans_cm for r in ok]) ** 2))),
        "rmse_r": math.sqrt(float(np.sum(w * np.array([r.rmse_rot_deg for r in ok]) ** 2))),
        "p95": _mean(ok, "p95_trans_cm"), "max": max(r.max_trans_cm for r in ok),
        "o10": float(np.sum([r.over_10cm_s for r in ok if not math.isnan(r.over_10cm_s)])),
        "o20": float(np.sum([r.over_20cm_s for r in ok if not math.isnan(r.over_20cm_s)])),
        "inside": (sum(v * k for v, k in inside) / sum(k for _, k in inside)) if inside else math.nan,
        "wrong": float(np.sum([r.confidently_wrong_s for r in ok if not math.isnan(r.confidently_wrong_s)])),
    }


def _pooled_line(name: str, p: dict) -> str:
    if not p:
        return f"| {name} | failed | | | | | | |"
    inside = "–" if math.isnan(p["inside"]) else f"{100 * p['inside']:.0f} %"
    failed = "" if p["ok"] == p["runs"] else f" ({p['runs'] - p['ok']} failed)"
    return (f"| {name} | {p['rmse_t']:.2f} / {p['rmse_r']:.2f}{failed} | {p['p95']:.1f} | {p['max']:.1f} | "
            f"{p['o10']:.1f} | {p['o20']:.1f} | {inside} | {p['wrong']:.1f} |")


def write_pooled(path: str, ctx: dict, results: list, methods: list, sequences: list[str]) -> None:
    """DIR/results.md of a many-building run: pooled per scenario and method, then per building."""
    rows = [r for res in results for r in res.rows]
    tracking = [m for m in methods if m.kind != "offline" and any(r.method == m.name for r in rows)]
    L = [f"# Scenario bench: {ctx['split']} set, {len(results)} buildings", "",
         f"`{ctx['command']}`", "",
         f"World model {ctx['world_model']}, LiDAR {ctx['sensor']}, runner {ctx['runner']}; seed {ctx['seed']}, "
         f"{ctx['duration']:.0f} s per sequence, {ctx['runs']} run(s) per stochastic method; synthetic office seeds "
         f"{', '.join(map(str, ctx['office_seeds'])) or 'none'}; wall time {ctx['wall_s'] / 60:.1f} min. Each "
         "building's own results.md is in its folder.", "",
         "Buildings: " + ", ".join(f"[{res.building}]({res.building.replace('/', '_').replace(' ', '_')}/results.md)"
                                   for res in results), ""]
    if ctx.get("skipped"):
        L += ["Not run (the storey cannot be driven or planned; nothing of it is in the tables): " +
              "; ".join(f"{name}: {reason}" for name, reason in ctx["skipped"]), ""]
    L += ["## Tracking, pooled over the buildings", "",
          "RMSE over every estimate of every run (cm / deg); p95: mean of the runs' 95th percentiles; max: the worst "
          "run's; seconds off and confidently wrong: summed over the runs; inside 95 %: share of estimates inside "
          "their reported 95 % ellipse (honest: 90-98 %).", ""]
    for scen in SCENARIOS:
        seqs = [s for s in sequences if s.startswith(scen)]
        if not seqs:
            continue
        L += [f"### {scen} ({', '.join(seqs)})", "",
              "| method | RMSE [cm / deg] | p95 [cm] | max [cm] | s > 10 cm | s > 20 cm | inside 95 % | confidently wrong [s] |",
              "|---|---|---|---|---|---|---|---|"]
        for m in tracking:
            L.append(_pooled_line(m.name, _pool([r for r in rows if r.method == m.name and r.sequence in seqs])))
        L.append("")
    L += ["## Per building: translational RMSE [cm] (S1 / S2 / S3, pooled over -1 and -2)", "",
          "| building | " + " | ".join(m.name for m in tracking) + " |", "|---|" + "---|" * len(tracking)]
    for res in results:
        cells = []
        for m in tracking:
            parts = []
            for scen in SCENARIOS:
                p = _pool([r for r in res.rows if r.method == m.name and r.sequence.startswith(scen)])
                parts.append(f"{p['rmse_t']:.1f}" if p else "–")
            cells.append(" / ".join(parts))
        L.append(f"| {res.building} | " + " | ".join(cells) + " |")
    glob = [m for m in methods if m.kind == "global" and any(r.method == m.name for r in rows)]
    if glob:
        L += ["", "## Global localization, pooled", "",
              "| method | scenario | converged | median / p90 time [s] | first hand-off > 0.5 m off |", "|---|---|---|---|---|"]
        for m in glob:
            for scen in SCENARIOS:
                rs = [r for r in rows if r.method == m.name and r.sequence.startswith(scen)]
                if not rs:
                    continue
                good = [r.convergence_time_s for r in rs if r.converged == "yes"]
                ho = [r for r in rs if not math.isnan(r.handoff_error_m)]
                t = f"{np.median(good):.1f} / {np.percentile(good, 90):.1f}" if good else "–"
                L.append(f"| {m.name} | {scen} | {len(good)}/{len(rs)} | {t} | "
                         f"{sum(r.handoff_error_m > 0.5 for r in ho)}/{len(ho)} |")
    L += ["", "## Cost", "",
          "| building | sequences | bags [MB] | simulation [s] | setup [s] | wall [s] |", "|---|---|---|---|---|---|"]
    for res in results:
        mb = sum(s.summary.get("bag_bytes", 0) for s in res.sequences.values()) / 1e6
        sim = sum(0.0 if s.reused else s.summary.get("call_wall_s", 0.0) for s in res.sequences.values())
        L.append(f"| {res.building} | {len(res.sequences)} | {mb:.0f} | {sim:.0f} | {res.setup_s:.0f} | {res.wall_s:.0f} |")
    with open(path, "w") as f:
        f.write("\n".join(L).rstrip() + "\n")
