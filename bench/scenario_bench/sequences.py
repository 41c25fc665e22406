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
from .grid import FREE, OCCUPIED, save_map
from .render import render_worlds
from .scenario import ScenarioConfig, ScenarioSet, build_scenarios, stream_rng
from .simulate import SimOptions, simulate_run
from .storey import Storey

WORLD_MODELS = ("ifc3d", "raster")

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
    world_mesh: str | None = None   # the 3D world (ifc3d), else the laser saw world_yaml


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


@dataclass
class WorldOptions:
    model: str = "ifc3d"             # ifc3d: the IFC's triangles in 3D; raster: the design map's cells
    closed_doors: float = 0.0        # ifc3d: share of the doors the route does not use that are closed


def generate(out_dir: str, storey: Storey, names: list[str], cfg: ScenarioConfig, sim: SimOptions,
             people_cfg: people_mod.PeopleConfig | None = None, regenerate: bool = False,
             log=print, world: WorldOptions | None = None) -> tuple[ScenarioSet, dict[str, Sequence]]:
    people_cfg = people_cfg or people_mod.PeopleConfig()
    world = world or WorldOptions()
    if world.model not in WORLD_MODELS:
        raise SequenceError(f"unknown world model '{world.model}' (choose from {', '.join(WORLD_MODELS)})")
    ifc = None
    if world.model == "ifc3d":
        from .ifc_world import IfcWorldError, load_storey_world
        from .world3d import obstacle_masks
        if not storey.ifc_path or not os.path.isfile(storey.ifc_path):
            raise SequenceError(f"{storey.yaml_path}: the 3D world model needs the storey's IFC (the sidecar names "
                                f"{storey.ifc_path or 'none'}); use --world-model raster for a map without one")
        try:
            ifc = load_storey_world(storey.ifc_path, storey.floor_z, os.path.join(out_dir, "cache"))
        except IfcWorldError as e:
            raise SequenceError(str(e)) from None
        cfg = replace(cfg, laser_height=sim.laser_z)
        sim = replace(sim, floor_z=storey.floor_z)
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
    scen = build_scenarios(storey, planned, log=log,
                           obstacles=obstacle_masks(ifc, sim.laser_z) if ifc is not None else None)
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
    meshes, worlds3d = {}, None
    if ifc is not None:
        from .world3d import build_worlds, doors_off_route, footprint_mask, section_mask
        off = doors_off_route(ifc, np.stack([route.x, route.y], axis=1))
        rng = stream_rng(cfg.seed, "closed-doors")
        closed = sorted(int(d) for d in rng.permutation(off)[:int(round(world.closed_doors * len(off)))]) if off else []
        for d in closed:  # closed doors: walls for the people and the pictures too
            door = ifc.doors[d]
            for w in scen.worlds.values():
                w.grid.cells[section_mask(door, w.grid, storey.floor_z + sim.laser_z) & (w.grid.cells == FREE)] = OCCUPIED
                w.blocked |= footprint_mask(door, w.grid, storey.floor_z)
        worlds3d = build_worlds(ifc, scen, closed)
        for name, m in worlds3d.meshes.items():
            meshes[name] = os.path.join(worlds_dir, name + ".ply")
            m.write_ply(meshes[name])
        log(f"[bench] 3D worlds from {storey.ifc_path}: " + ", ".join(
            f"{n} {c['triangles']} triangles ({c['glass_triangles']} glass, {c['ifc_furniture']} IFC furniture)"
            for n, c in worlds3d.counts.items()) + f"; {len(closed)} of {len(ifc.doors)} doors closed")
    yamls = {}
    for name, w in scen.worlds.items():
        yamls[name] = save_map(w.grid, os.path.join(worlds_dir, name))
        with open(os.path.join(worlds_dir, name + ".json"), "w") as f:
            d = w.describe(scen.rooms)
            d["world_model"] = world.model
            if worlds3d is not None:
                d["mesh"] = os.path.basename(meshes[name])
                d["mesh_counts"] = worlds3d.counts[name]
                d["closed_doors"] = worlds3d.closed_doors
                d["ifc_elements"] = ifc.element_counts
                d["ifc_glass_elements"] = ifc.glass_by_role
            json.dump(d, f, indent=1)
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
        wname = name[:2]
        with_people = name.endswith("-2")
        bag = os.path.join(seq_dir, name + ".bag")
        meta_path = os.path.join(seq_dir, name + ".json")
        # v3: the sensor model's effects, 3D worlds (bags of v2 are simulated again)
        key = _digest(yamls[wname], os.path.splitext(yamls[wname])[0] + ".pgm", meshes.get(wname), route_csv,
                      people_csv.get(wname) if with_people else None, sim.args(), "simulate_run v3")
        seq = Sequence(name, wname, with_people, bag, yamls[wname], storey.yaml_path, world_mesh=meshes.get(wname))
        if not regenerate and os.path.isfile(bag) and os.path.isfile(meta_path):
            with open(meta_path) as f:
                meta = json.load(f)
            if meta.get("key") == key:
                seq.summary, seq.reused = meta["summary"], True
                sequences[name] = seq
                log(f"[bench] {name}: reusing {bag}")
                continue
        log(f"[bench] {name}: simulating {cfg.route.duration:.0f} s in {wname} ({world.model})"
            f"{' (kidnapped at %.0f s)' % sim.kidnap_at if kidnap else ''}"
            f"{' with %d walking people' % len(np.unique(tracks[wname]['id'])) if with_people else ''} ...")
        summary = simulate_run(yamls[wname], route_csv, bag, sim, people_csv.get(wname) if with_people else None,
                               timeout=60.0 + 2.0 * route.duration, world_mesh=meshes.get(wname))
        summary.update({
            "route_length_m": round(route.length, 2), "route_mean_speed": round(float(route.speeds().mean()), 3),
            "route_max_speed": round(float(route.speeds().max()), 3), "route_stops": route.stops,
            "rooms_visited": route.rooms_visited,
            "people": int(len(np.unique(tracks[wname]["id"]))) if with_people else 0,
            "closest_person_m": round(people_mod.closest_approach(tracks[wname], route), 3) if with_people else None,
        })
        with open(meta_path, "w") as f:
            json.dump({"key": key, "summary": summary}, f, indent=1)
        seq.summary = summary
        sequences[name] = seq
        log(f"[bench] {name}: {summary['bag_bytes'] / 1e6:.1f} MB, {summary['duration_s']:.0f} s simulated in "
            f"{summary['wall_s']:.1f} s ({summary['speed']:.0f}x real time)")
    return scen, sequences
