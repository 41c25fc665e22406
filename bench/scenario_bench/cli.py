"""bench/run: the paper's evaluation as one command (see bench/README.md)."""
from __future__ import annotations

import argparse
import math
import os
import shlex
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace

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
from .buildings import REPORT_OFFICES, Building, BuildingError, all_buildings, fresh_office_seeds, select
from .sequences import WORLD_MODELS, SequenceError, WorldOptions, generate, parse_names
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
    p.add_argument("--runs", type=int, default=None,
                   help="runs per stochastic method and sequence (default 30; 1 with --buildings / --split)")
    p.add_argument("--duration", type=float, default=None,
                   help="seconds per sequence (default 150; 60 with --buildings / --split)")
    p.add_argument("--buildings", help="run on many buildings: comma-separated names (MODEL/STOREY, MODEL for all its "
                   "usable storeys, office-SEED) or 'all' of the split (see --list-buildings)")
    p.add_argument("--split", choices=("tune", "report", "all"), default=None,
                   help="with --buildings: the tuning set, the report set (default: it includes fresh synthetic "
                        "offices) or all")
    p.add_argument("--office-seeds", help="report set: these synthetic office seeds (comma-separated) instead of "
                   f"{REPORT_OFFICES} fresh ones (to repeat a report)")
    p.add_argument("--list-buildings", action="store_true", help="list the buildings of --split and exit")
    p.add_argument("--replay-args", action="append", default=[], metavar="METHOD=ARGS",
                   help="extra arguments for a method's replay, e.g. graph_localizer='--set scan_to_scan_matches=0' "
                        "(repeatable; for trying parameters on the tuning set)")
    p.add_argument("--runner", choices=("replay", "ros"), default="replay",
                   help="replay (default): each method's in-process replay where the registry gives one (the nodelet's "
                        "core on the bag, as fast as a core allows); ros: launch files and rosbag play --clock")
    p.add_argument("--seed", type=int, default=1, help="seed of worlds, route, people and sensor noise (default 1)")
    p.add_argument("--rate", type=float, default=1.0, help="rosbag play rate (default 1.0, real time)")
    p.add_argument("--jobs", type=int, default=1, help="localizer runs in parallel, each with its own master (default 1)")
    p.add_argument("--people", type=int, default=0, help="walking people in -2 sequences (default: one per 35 m², >= 2)")
    p.add_argument("--kidnap-at", type=float, default=-1.0, help="teleport the robot T s into every sequence")
    p.add_argument("--noise-free", action="store_true", help="exact ranges and odometry (debugging)")
    p.add_argument("--regenerate", action="store_true", help="simulate the bags again even if their inputs are unchanged")
    p.add_argument("--fail-fast", action="store_true", help="stop at the first failed run")
    p.add_argument("--threads", type=int, default=1, help="ray-casting threads of the simulator (default 1)")
    p.add_argument("--world-model", choices=WORLD_MODELS, default=None,
                   help="what the simulated LiDAR sees: ifc3d (default with an IFC: the IFC's triangles in 3D, its "
                        "furniture and glass included) or raster (the design map's cells, as before; default with --map)")
    p.add_argument("--closed-doors", type=float, default=0.0,
                   help="ifc3d: share of the doors the route does not use that are closed (default 0: all open)")
    p.add_argument("--sensor", choices=("ust10lx", "ideal"), default="ust10lx",
                   help="LiDAR model: ust10lx (default: a Hokuyo UST-10LX through urg_node: mixed pixels, glass, "
                        "grazing dropouts, error codes, the sweep's skew) or ideal (Gaussian noise only, instantaneous)")
    p.add_argument("--laser-height", type=float, default=None,
                   help="LiDAR height above the floor [m] (default: the design map's cut height)")
    a = p.parse_args(argv)
    multi = bool(a.buildings or a.split or a.list_buildings)
    a.split = a.split or ("report" if multi else None)
    a.runs = a.runs if a.runs is not None else (1 if multi else 30)
    a.duration = a.duration if a.duration is not None else (60.0 if multi else 150.0)
    if multi and (a.map or a.ifc != DEFAULT_IFC or a.storey):
        p.error("--buildings / --split choose the buildings themselves: drop --ifc, --storey and --map")
    if not a.list_methods and not a.out:
        p.error("--out DIR is required")
    if a.runs < 1 or a.jobs < 1 or a.rate <= 0 or a.duration < 10:
        p.error("--runs and --jobs must be >= 1, --rate > 0, --duration >= 10")
    extra = {}
    for item in a.replay_args:
        name, sep, args = item.partition("=")
        if not sep or not name:
            p.error(f"--replay-args {item}: expected METHOD=ARGS")
        extra[name] = extra.get(name, []) + shlex.split(args)
    a.replay_args = extra
    if not 0.0 <= a.closed_doors <= 1.0:
        p.error("--closed-doors must lie in [0, 1]")
    if a.laser_height is not None and not 0.05 <= a.laser_height <= 2.0:
        p.error("--laser-height must lie in [0.05, 2.0] m")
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


@dataclass
class BuildingRun:
    building: str
    storey: object
    rows: list
    sequences: dict
    skipped: dict
    methods: list
    setup_s: float
    wall_s: float


def _storey_of(b: Building, out: str, log):
    """The design storey of a building (converted from its IFC; a synthetic office written first)."""
    if b.office_seed is not None:
        from .office import write_office
        ifc = os.path.join(out, "..", "models", f"{b.name}.ifc")
        if not os.path.isfile(ifc):
            log(f"[bench] writing the synthetic office {b.name} ...")
            write_office(ifc, b.office_seed)
        return convert_ifc(os.path.abspath(ifc), os.path.join(out, "design"), None, log=log)
    return convert_ifc(b.ifc, os.path.join(out, "design"), b.storey, log=log)


def run_building(a, storey, names, registry, wanted, out, log, building: str = "", argv=None,
                 errors: list | None = None) -> BuildingRun | None:
    """Worlds, sequences and every method's runs for one storey into `out` (its results.md, runs.csv, plots);
    None when the storey cannot be used (the error is logged, and appended to `errors`)."""
    t_start = time.monotonic()
    base_values = {"bench": BENCH_DIR, "workspace": WORKSPACE}
    os.makedirs(out, exist_ok=True)
    t_setup = time.monotonic()
    log(f"[bench] as-designed map: {storey.yaml_path} ({storey.model} / {storey.name}, "
        f"{len(storey.spaces)} rooms, {len(storey.doors)} doors)")
    try:
        cfg = ScenarioConfig(seed=a.seed)
        cfg.route = replace(cfg.route, duration=a.duration)
        laser_height = a.laser_height if a.laser_height is not None else storey.cut_height
        cfg.laser_height = laser_height
        sim = SimOptions(seed=a.seed, noise_free=a.noise_free, kidnap_at=a.kidnap_at, threads=a.threads,
                         sensor=a.sensor, laser_z=laser_height)
        world_model = a.world_model or ("raster" if a.map else "ifc3d")
        scen, sequences = generate(out, storey, names, cfg, sim, PeopleConfig(count=a.people), a.regenerate, log,
                                   WorldOptions(world_model, a.closed_doors))
    except (StoreyError, MapError, PlanningError, SequenceError, SimulationError, ToolError) as e:
        log(f"bench/run: error: {e}")
        if errors is not None:
            errors.append(str(e))
        return None
    setup_s = time.monotonic() - t_setup - sum(0.0 if s.reused else s.summary.get("call_wall_s", 0.0)
                                               for s in sequences.values())

    # Methods: skip those that cannot run here, with the reason.
    methods, skipped = [], {}
    for name in wanted:
        m = registry[name]
        if name in a.replay_args and m.replay:
            m = replace(m, replay=m.replay + a.replay_args[name])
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
                              sequence=s, building=building)
                tasks.append((m, seq, k, n, values))
    stop = False

    def do(task):
        m, seq, k, n, values = task
        work = os.path.join(out, "runs", m.name, seq.name, f"run_{k:02d}")
        res = run_once(m, seq, k, values, work, a.rate, log, runner=a.runner)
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
        log(f"[bench] {building + ' ' if building else ''}{m.name} {seq.name} run {k + 1}/{n}: {what} ({r.wall_s:.1f} s)")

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
           "runs": a.runs, "setup_s": setup_s, "runner": a.runner,
           "world_model": a.world_model or ("raster" if a.map else "ifc3d"), "sensor": a.sensor,
           "command": "bench/run " + " ".join(shlex.quote(x) for x in (sys.argv[1:] if argv is None else argv))}
    write_results(os.path.join(out, "results.md"), ctx, rows, [registry[n] for n in wanted], sequences, skipped, figures)
    failed = sum(r.status != "ok" for r in rows)
    log(f"[bench] wrote {os.path.join(out, 'results.md')}, runs.csv ({len(rows)} runs, {failed} failed), plots/")
    return BuildingRun(building or f"{storey.model}/{storey.name}", storey, rows, sequences, skipped, methods, setup_s,
                       time.monotonic() - t_start)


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
    out = os.path.abspath(a.out) if a.out else None
    if a.split:
        return _main_buildings(a, names, registry, wanted, out, argv)
    os.makedirs(out, exist_ok=True)
    try:
        if a.map:
            storey = load_storey(a.map, a.sidecar)
        else:
            storey_name = a.storey
            if storey_name is None and os.path.basename(a.ifc) == "AC20-FZK-Haus.ifc":
                storey_name = "Erdgeschoss"
            storey = convert_ifc(a.ifc, os.path.join(out, "design"), storey_name, log=log)
    except (StoreyError, MapError) as e:
        log(f"bench/run: error: {e}")
        return 2
    return 0 if run_building(a, storey, names, registry, wanted, out, log, argv=argv) is not None else 2


def _main_buildings(a, names, registry, wanted, out, argv) -> int:
    """Many buildings: each into DIR/<building>/ (as a single run), pooled into DIR/results.md and runs.csv."""
    t0 = time.monotonic()
    work = out or os.path.abspath("bench-buildings")
    try:
        seeds = [int(s) for s in a.office_seeds.split(",")] if a.office_seeds else (
            fresh_office_seeds() if a.split in ("report", "all") else [])
    except ValueError:
        log(f"bench/run: error: --office-seeds {a.office_seeds}: expected comma-separated integers")
        return 2
    named = [n.strip() for n in (a.buildings or "").split(",") if n.strip().startswith("office-")]
    for n in named:
        try:
            seeds.append(int(n.split("-", 1)[1]))
        except ValueError:
            log(f"bench/run: error: --buildings {n}: an office is office-SEED")
            return 2
    asked = [n.strip() for n in (a.buildings or "all").split(",") if n.strip()]
    models = None if "all" in asked else {n.split("/")[0] for n in asked}
    try:
        buildings = select(all_buildings(work, seeds, log if not a.list_buildings else (lambda *_: None), models=models),
                           a.split, a.buildings)
    except BuildingError as e:
        log(f"bench/run: error: {e}")
        return 2
    if a.list_buildings:
        for b in buildings:
            log(b.name)
        return 0
    os.makedirs(work, exist_ok=True)
    log(f"[bench] {a.split} set: {len(buildings)} buildings: {', '.join(b.name for b in buildings)}")
    results = []
    skipped = []  # (building, reason): listed in the pooled results.md, nothing silently left out
    for b in buildings:
        bout = os.path.join(work, b.slug)
        try:
            storey = _storey_of(b, bout, log)
        except (StoreyError, MapError) as e:
            log(f"[bench] {b.name}: skipped: {e}")
            skipped.append((b.name, str(e)))
            continue
        errors: list = []
        res = run_building(a, storey, names, registry, wanted, bout, log, building=b.name, argv=argv, errors=errors)
        if res is not None:
            results.append(res)
        else:
            skipped.append((b.name, "; ".join(errors) or "failed"))
    if not results:
        log("bench/run: error: no building could be run")
        return 2
    rows = [r for res in results for r in res.rows]
    write_runs_csv(rows, os.path.join(work, "runs.csv"))
    from .report import write_pooled
    ctx = {"split": a.split, "seed": a.seed, "duration": a.duration, "runs": a.runs, "runner": a.runner,
           "world_model": a.world_model or "ifc3d", "sensor": a.sensor, "office_seeds": sorted(set(seeds)),
           "wall_s": time.monotonic() - t0, "skipped": skipped,
           "command": "bench/run " + " ".join(shlex.quote(x) for x in (sys.argv[1:] if argv is None else argv))}
    write_pooled(os.path.join(work, "results.md"), ctx, results, [registry[n] for n in wanted], names)
    log(f"[bench] wrote {os.path.join(work, 'results.md')} and runs.csv: {len(results)} buildings, {len(rows)} runs, "
        f"{time.monotonic() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
