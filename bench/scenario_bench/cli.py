"""bench/run: the paper's evaluation as one command (see bench/README.md)."""
from __future__ import annotations

import argparse
import math
import os
import shlex
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace

import numpy as np

from . import plots
from .evaluate import RunRow, run_once, save_output
from .grid import MapError
from .gridplan import PlanningError
from .methods import RegistryError, load_registry
from .people import PeopleConfig
from .report import write_results, write_runs_csv
from .ros_tools import ToolError
from .scenario import ScenarioConfig
from .sequences import SequenceError, generate, parse_names
from .simulate import SimOptions, SimulationError
from .storey import StoreyError, convert_ifc, load_storey
from .trajectories import read_topic

BENCH_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
WORKSPACE = os.path.dirname(BENCH_DIR)
DEFAULT_IFC = os.path.normpath(os.path.join(WORKSPACE, "..", "shared", "data", "ifc", "AC20-FZK-Haus.ifc"))


def parse_args(argv):
    p = argparse.ArgumentParser(prog="bench/run", description=(
        "The scenario bench: simulated robot runs in as-built worlds that differ from the BIM, played against "
        "the localizers, scored with evo. Writes DIR/results.md, DIR/runs.csv, DIR/plots/, bags in DIR/seq/."))
    p.add_argument("--out", required=False, help="output folder DIR")
    p.add_argument("--ifc", default=DEFAULT_IFC, help="IFC model (default: the FZK-Haus)")
    p.add_argument("--storey", help="storey name or id (default: Erdgeschoss for the FZK-Haus, else the one at elevation 0)")
    p.add_argument("--map", help="use this as-designed map_server yaml instead of converting --ifc")
    p.add_argument("--sidecar", help="with --map: its ifc2ogm sidecar (.json) with rooms and doors")
    p.add_argument("--scenarios", help="sequences, comma separated (default: S1-1,S1-2,S2-1,S2-2,S3-1,S3-2)")
    p.add_argument("--methods", help="methods from the registry, comma separated (default: all)")
    p.add_argument("--methods-file", default=os.path.join(BENCH_DIR, "methods.yaml"), help="method registry")
    p.add_argument("--list-methods", action="store_true", help="list the registry's methods and exit")
    p.add_argument("--runs", type=int, default=30, help="runs per stochastic method and sequence (default 30)")
    p.add_argument("--duration", type=float, default=150.0, help="seconds per sequence (default 150)")
    p.add_argument("--seed", type=int, default=1, help="seed of worlds, route, people and sensor noise (default 1)")
    p.add_argument("--rate", type=float, default=1.0, help="rosbag play rate (default 1.0, real time)")
    p.add_argument("--jobs", type=int, default=1, help="localizer runs in parallel, each with its own master (default 1)")
    p.add_argument("--people", type=int, default=0, help="walking people in -2 sequences (default: one per 35 m², >= 2)")
    p.add_argument("--kidnap-at", type=float, default=-1.0, help="teleport the robot T s into every sequence")
    p.add_argument("--noise-free", action="store_true", help="exact ranges and odometry (debugging)")
    p.add_argument("--regenerate", action="store_true", help="simulate the bags again even if their inputs are unchanged")
    p.add_argument("--fail-fast", action="store_true", help="stop at the first failed run")
    p.add_argument("--threads", type=int, default=1, help="ray-casting threads of the simulator (default 1)")
    a = p.parse_args(argv)
    if not a.list_methods and not a.out:
        p.error("--out DIR is required")
    if a.runs < 1 or a.jobs < 1 or a.rate <= 0 or a.duration < 10:
        p.error("--runs and --jobs must be >= 1, --rate > 0, --duration >= 10")
    return a


def log(msg: str) -> None:
    print(msg, flush=True)


def list_methods(methods, values) -> None:
    for m in methods.values():
        why = m.unavailable(values)
        state = "available" if why is None else f"unavailable ({why})"
        log(f"{m.name:24s} {m.kind:9s} {'stochastic' if m.stochastic else 'deterministic':13s} {state}")
        if m.description:
            log(f"{'':24s} {m.description}")


def main(argv=None) -> int:
    a = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        registry = load_registry(a.methods_file)
    except RegistryError as e:
        log(f"bench/run: error: {e}")
        return 2
    base_values = {"bench": BENCH_DIR, "workspace": WORKSPACE}
    if a.list_methods:
        list_methods(registry, base_values)
        return 0
    wanted = list(registry)
    if a.methods:
        wanted = [m.strip() for m in a.methods.split(",") if m.strip()]
        unknown = [m for m in wanted if m not in registry]
        if unknown:
            log(f"bench/run: error: unknown method(s) {', '.join(unknown)} in {a.methods_file} "
                f"(known: {', '.join(registry)})")
            return 2
    try:
        names = parse_names(a.scenarios)
    except SequenceError as e:
        log(f"bench/run: error: {e}")
        return 2
    out = os.path.abspath(a.out)
    os.makedirs(out, exist_ok=True)
    t_setup = time.monotonic()
    try:
        if a.map:
            storey = load_storey(a.map, a.sidecar)
        else:
            storey_name = a.storey
            if storey_name is None and os.path.basename(a.ifc) == "AC20-FZK-Haus.ifc":
                storey_name = "Erdgeschoss"
            storey = convert_ifc(a.ifc, os.path.join(out, "design"), storey_name, log=log)
        log(f"[bench] as-designed map: {storey.yaml_path} ({storey.model} / {storey.name}, "
            f"{len(storey.spaces)} rooms, {len(storey.doors)} doors)")
        cfg = ScenarioConfig(seed=a.seed)
        cfg.route = replace(cfg.route, duration=a.duration)
        sim = SimOptions(seed=a.seed, noise_free=a.noise_free, kidnap_at=a.kidnap_at, threads=a.threads)
        scen, sequences = generate(out, storey, names, cfg, sim, PeopleConfig(count=a.people), a.regenerate, log)
    except (StoreyError, MapError, PlanningError, SequenceError, SimulationError, ToolError) as e:
        log(f"bench/run: error: {e}")
        return 2
    setup_s = time.monotonic() - t_setup - sum(0.0 if s.reused else s.summary.get("call_wall_s", 0.0)
                                               for s in sequences.values())

    # Methods: skip those that cannot run here, with the reason.
    methods, skipped = [], {}
    for name in wanted:
        m = registry[name]
        why = m.unavailable(base_values)
        if why:
            skipped[name] = why
            log(f"[bench] skipping {name}: {why}")
        else:
            methods.append(m)
    pbstream = None
    if any(m.needs("pbstream") for m in methods):
        try:
            pbstream = storey.pbstream()
            log(f"[bench] pose-graph map: {pbstream}")
        except (StoreyError, ToolError) as e:
            for m in [m for m in methods if m.needs("pbstream")]:
                skipped[m.name] = f"no pbstream: {e}"
                methods.remove(m)

    rows: list[RunRow] = []
    pooled, conv, first_est = {}, {}, {}
    truths = {}
    tasks = []
    for s, seq in sequences.items():
        truths[s] = read_topic(seq.bag, "/ground_truth")
        g = truths[s]
        for m in methods:
            n = a.runs if m.stochastic else 1
            for k in range(n):
                values = dict(base_values, map=storey.yaml_path, pbstream=pbstream or "", x0=f"{g.x[0]:.4f}",
                              y0=f"{g.y[0]:.4f}", yaw0=f"{g.yaw[0]:.5f}", seed=a.seed * 1000 + k, run=k,
                              sequence=s)
                tasks.append((m, seq, k, n, values))
    stop = False

    def do(task):
        m, seq, k, n, values = task
        work = os.path.join(out, "runs", m.name, seq.name, f"run_{k:02d}")
        res = run_once(m, seq, k, values, work, a.rate, log)
        save_output(res, os.path.join(work, "result.npz"))
        return task, res

    def collect(task, res):
        nonlocal stop
        m, seq, k, n, _ = task
        r = res.row
        rows.append(r)
        if r.status == "ok":
            if res.errors is not None:
                e = res.errors.trans
                if m.kind == "global" and not math.isnan(r.convergence_time_s) and r.converged == "yes":
                    e = e[res.errors.t >= truths[seq.name].t[0] + r.convergence_time_s]
                pooled.setdefault((m.name, seq.name), []).append(e)
            first_est.setdefault((m.name, seq.name), res.estimate)
            what = (f"{r.rmse_trans_cm:.2f} cm / {r.rmse_rot_deg:.2f} deg" if not math.isnan(r.rmse_trans_cm) else "")
            if m.kind == "global":
                what = (f"converged after {r.convergence_time_s:.1f} s, " if r.converged == "yes" else "did not converge, ") + what
        else:
            what = f"FAILED: {r.reason}"
            stop = stop or a.fail_fast
        if m.kind == "global":
            c = conv.setdefault((m.name, seq.name), ([], 0, 0))
            ok = r.status == "ok" and r.converged == "yes"
            conv[(m.name, seq.name)] = (c[0] + ([r.convergence_time_s] if ok else []), c[1] + int(ok), c[2] + 1)
        log(f"[bench] {m.name} {seq.name} run {k + 1}/{n}: {what} ({r.wall_s:.1f} s)")

    log(f"[bench] {len(tasks)} runs: " + ", ".join(f"{m.name} x{a.runs if m.stochastic else 1}" for m in methods))
    offline = [t for t in tasks if t[0].kind == "offline"]
    online = [t for t in tasks if t[0].kind != "offline"]
    for t in offline:
        if stop:
            break
        collect(*do(t))
    if online and not stop:
        with ThreadPoolExecutor(max_workers=a.jobs) as pool:
            futures = []
            for t in online:
                futures.append(pool.submit(do, t))
            for f in futures:
                collect(*f.result())
                if stop:
                    for g in futures:
                        g.cancel()
                    break

    # Outputs.
    rows.sort(key=lambda r: ([m.name for m in methods].index(r.method), names.index(r.sequence), r.run))
    write_runs_csv(rows, os.path.join(out, "runs.csv"))
    plot_dir = os.path.join(out, "plots")
    os.makedirs(plot_dir, exist_ok=True)
    method_names = [m.name for m in methods]
    figures = {"as-built worlds S1 / S2 / S3": "worlds/worlds.png"}
    errs = {k: np.concatenate(v) for k, v in pooled.items() if v}
    if plots.error_boxes(os.path.join(plot_dir, "translational_error.png"), errs, method_names, names):
        figures["translational error per method and sequence"] = "plots/translational_error.png"
    if plots.convergence_bars(os.path.join(plot_dir, "convergence_time.png"), conv, method_names, names):
        figures["global localization: convergence time"] = "plots/convergence_time.png"
    for s, seq in sequences.items():
        ests = {m: first_est.get((m, s)) for m in method_names}
        plots.trajectory_plot(os.path.join(plot_dir, f"trajectory_{s}.png"), s, scen.worlds[seq.world].grid,
                              scen.design, truths[s], ests, method_names)
        figures[f"trajectory {s}"] = f"plots/trajectory_{s}.png"
    ctx = {"model": storey.model, "storey": storey.name, "seed": a.seed, "duration": a.duration, "rate": a.rate,
           "runs": a.runs, "setup_s": setup_s,
           "command": "bench/run " + " ".join(shlex.quote(x) for x in (sys.argv[1:] if argv is None else argv))}
    write_results(os.path.join(out, "results.md"), ctx, rows, [registry[n] for n in wanted], sequences, skipped, figures)
    failed = sum(r.status != "ok" for r in rows)
    log(f"[bench] wrote {os.path.join(out, 'results.md')}, runs.csv ({len(rows)} runs, {failed} failed), plots/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
