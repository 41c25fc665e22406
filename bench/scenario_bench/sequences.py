"""The paper's six sequences (S1-1 ... S3-2: scenario, then -1 without and -2 with walking people): worlds,
route and people generated from one seed, simulated into bags under DIR/seq (reused while their inputs are
unchanged)."""
from __future__ import annotations

import hashlib
import json
import math
import os
import time
from dataclasses import dataclass, field, replace

import numpy as np

from . import people as people_mod
from .grid import save_map
from .render import render_worlds
from .scenario import ScenarioConfig, ScenarioSet, build_scenarios, stream_rng
from .simulate import SimOptions, simulate_run
from .storey import Storey

SEQUENCES = ("S1-1", "S1-2", "S2-1", "S2-2", "S3-1", "S3-2")


class SequenceError(Exception):
    pass


@dataclass
class Sequence:
    name: str
    world: str              # S1, S2, S3
    with_people: bool
    bag: str
    world_yaml: str
    design_yaml: str
    summary: dict = field(default_factory=dict)   # simulate_run's, plus generation facts
    reused: bool = False


def parse_names(spec: str | None) -> list[str]:
    if not spec:
        return list(SEQUENCES)
    names = [s.strip() for s in spec.split(",") if s.strip()]
    bad = [n for n in names if n not in SEQUENCES]
    if bad:
        raise SequenceError(f"unknown sequence(s) {', '.join(bad)}: choose from {', '.join(SEQUENCES)}")
    return [n for n in SEQUENCES if n in names]


def _digest(*parts) -> str:
    h = hashlib.sha1()
    for p in parts:
        if isinstance(p, str) and os.path.isfile(p):
            with open(p, "rb") as f:
                h.update(f.read())
        else:
            h.update(json.dumps(p, sort_keys=True, default=str).encode())
    return h.hexdigest()


def _kidnap_skip(route, at: float, min_skip: float = 10.0, distance: float = 3.0) -> float:
    """The shortest jump ahead along the route (>= min_skip s) that lands at least `distance` m away."""
    x0, y0, _ = route.pose_at(at)
    for s in np.arange(min_skip, route.duration - at, 0.5):
        x, y, _ = route.pose_at(at + s)
        if math.hypot(x - x0, y - y0) >= distance:
            return float(s)
    raise SequenceError(f"no kidnapping target {distance} m away after t={at} s along the route")


def generate(out_dir: str, storey: Storey, names: list[str], cfg: ScenarioConfig, sim: SimOptions,
             people_cfg: people_mod.PeopleConfig | None = None, regenerate: bool = False,
             log=print) -> tuple[ScenarioSet, dict[str, Sequence]]:
    people_cfg = people_cfg or people_mod.PeopleConfig()
    worlds_dir = os.path.join(out_dir, "worlds")
    seq_dir = os.path.join(out_dir, "seq")
    os.makedirs(worlds_dir, exist_ok=True)
    os.makedirs(seq_dir, exist_ok=True)
    kidnap = sim.kidnap_at >= 0
    planned = cfg
    if kidnap:
        # Plan long enough to jump ahead; the trajectory is cut to duration + jump below.
        planned = replace(cfg, route=replace(cfg.route, duration=cfg.route.duration + 60.0))
    t0 = time.monotonic()
    scen = build_scenarios(storey, planned, log=log)
    route = scen.route
    if kidnap:
        if not 0 < sim.kidnap_at < cfg.route.duration:
            raise SequenceError(f"--kidnap-at {sim.kidnap_at} s is outside the sequence (0..{cfg.route.duration} s)")
        sim.kidnap_skip = _kidnap_skip(route, sim.kidnap_at)
        keep = route.t <= cfg.route.duration + sim.kidnap_skip + 1e-9
        for a in ("t", "x", "y", "yaw"):
            setattr(route, a, getattr(route, a)[keep])
    log(f"[bench] scenarios generated in {time.monotonic() - t0:.1f} s: route {route.length:.0f} m in "
        f"{route.duration:.0f} s through {', '.join(route.rooms_visited)}")
    if route.left_out:
        log(f"[bench] note: not reachable from the route's part of the storey (left out): {', '.join(route.left_out)}")
    route_csv = os.path.join(worlds_dir, "route.csv")
    route.write_csv(route_csv)
    yamls = {}
    for name, w in scen.worlds.items():
        yamls[name] = save_map(w.grid, os.path.join(worlds_dir, name))
        with open(os.path.join(worlds_dir, name + ".json"), "w") as f:
            json.dump(w.describe(scen.rooms), f, indent=1)
    tracks, people_csv = {}, {}
    for name, w in scen.worlds.items():
        if f"{name}-2" not in names:
            continue
        pc = people_cfg
        if name == "S3":  # people hurry in the disaster scenario
            pc = replace(people_cfg, speed=(1.5, 2.0))
        tracks[name] = people_mod.walk_people(w.blocked, w.grid, scen.rooms, route, pc, stream_rng(cfg.seed, "people-" + name))
        people_csv[name] = os.path.join(worlds_dir, f"people_{name}.csv")
        people_mod.write_csv(tracks[name], people_csv[name])
    render_worlds(os.path.join(worlds_dir, "worlds.png"), scen, tracks or None)

    sequences = {}
    for name in names:
        world = name[:2]
        with_people = name.endswith("-2")
        bag = os.path.join(seq_dir, name + ".bag")
        meta_path = os.path.join(seq_dir, name + ".json")
        # v2: /tf_static recorded latched (bags of v1 are simulated again)
        key = _digest(yamls[world], os.path.splitext(yamls[world])[0] + ".pgm", route_csv,
                      people_csv.get(world) if with_people else None, sim.args(), "simulate_run v2")
        seq = Sequence(name, world, with_people, bag, yamls[world], storey.yaml_path)
        if not regenerate and os.path.isfile(bag) and os.path.isfile(meta_path):
            with open(meta_path) as f:
                meta = json.load(f)
            if meta.get("key") == key:
                seq.summary, seq.reused = meta["summary"], True
                sequences[name] = seq
                log(f"[bench] {name}: reusing {bag}")
                continue
        log(f"[bench] {name}: simulating {cfg.route.duration:.0f} s in {world}"
            f"{' (kidnapped at %.0f s)' % sim.kidnap_at if kidnap else ''}"
            f"{' with %d walking people' % len(np.unique(tracks[world]['id'])) if with_people else ''} ...")
        summary = simulate_run(yamls[world], route_csv, bag, sim, people_csv.get(world) if with_people else None,
                               timeout=60.0 + 2.0 * route.duration)
        summary.update({
            "route_length_m": round(route.length, 2), "route_mean_speed": round(float(route.speeds().mean()), 3),
            "route_max_speed": round(float(route.speeds().max()), 3), "route_stops": route.stops,
            "rooms_visited": route.rooms_visited,
            "people": int(len(np.unique(tracks[world]["id"]))) if with_people else 0,
            "closest_person_m": round(people_mod.closest_approach(tracks[world], route), 3) if with_people else None,
        })
        with open(meta_path, "w") as f:
            json.dump({"key": key, "summary": summary}, f, indent=1)
        seq.summary = summary
        sequences[name] = seq
        log(f"[bench] {name}: {summary['bag_bytes'] / 1e6:.1f} MB, {summary['duration_s']:.0f} s simulated in "
            f"{summary['wall_s']:.1f} s ({summary['speed']:.0f}x real time)")
    return scen, sequences
