"""The three as-built worlds of the paper's scenarios, generated from the as-designed storey:

- S1: the BIM as it is.
- S2: an office in use: furniture along the walls and in the rooms, a few partitions shifted by 5-15 cm,
  one partition added (with a doorway) and one removed.
- S3: S2 after a disaster: heavy clutter everywhere and more partitions missing.

The robot's route is planned once, in the free space all worlds share, so the sequences differ only in
what the laser sees. Everything is drawn from one seed (each step from its own stream, so changing one
step's parameters leaves the others alone).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from shapely.geometry import LineString, Point
from shapely.ops import unary_union

from . import furniture, partitions
from .furniture import Furnisher, Piece
from .gridplan import GridPlanner, PlanningError
from .grid import FREE, OCCUPIED, GridMap
from .rooms import EXTERIOR, PARTITION, Face, Room, find_rooms, point_in_room
from .route import Route, RouteConfig, check_drivable, plan_route
from .storey import Storey

SCENARIOS = ("S1", "S2", "S3")


@dataclass
class ScenarioConfig:
    seed: int = 1
    world_resolution: float = 0.0      # m; 0 = half the design map's (see bench/README.md)
    wall_coverage: float = 0.55        # S2: share of each room's wall length hidden by furniture
    shifted_walls: int = 2             # S2: partitions moved
    shift_range: tuple[float, float] = (0.05, 0.15)  # m
    added_partition_thickness: float = 0.1  # m (drywall)
    doorway_width: float = 1.0         # m, in the added partition
    s3_removed_partitions: int = 2     # S3: partitions missing on top of S2's removed one
    clutter_density: float = 0.8       # S3: debris pieces per m² of floor (as many as fit off the route)
    door_keepout: float = 0.8          # m around doors kept free of furniture
    laser_height: float = 0.3          # m above the floor: where the raster worlds are cut from the solids
    route: RouteConfig = field(default_factory=RouteConfig)


@dataclass
class World:
    name: str
    grid: GridMap               # what the LiDAR sees (the map the simulator ray-casts)
    blocked: np.ndarray         # what the robot cannot drive through (whole footprints)
    pieces: list[Piece] = field(default_factory=list)
    changes: list[dict] = field(default_factory=list)
    coverage: dict = field(default_factory=dict)

    def describe(self, rooms: list[Room]) -> dict:
        return {
            "name": self.name,
            "resolution": self.grid.resolution,
            "changes": self.changes,
            "pieces": [{"kind": p.kind, "category": p.category, "room": rooms[p.room].name if p.room >= 0 else None,
                        "footprint": [list(map(lambda v: round(v, 4), c)) for c in p.footprint.exterior.coords]}
                       for p in self.pieces],
            "wall_coverage": {rooms[i].name: {"hidden_m": round(h, 2), "wall_m": round(t, 2)}
                              for i, (h, t) in self.coverage.items()},
        }


@dataclass
class ScenarioSet:
    storey: Storey
    design: GridMap      # the as-designed map on the world's grid
    rooms: list[Room]
    worlds: dict[str, World]
    route: Route
    planner: GridPlanner  # on the free space shared by all worlds


def stream_rng(seed: int, stream: str) -> np.random.Generator:
    """An independent random stream per generation step, from the bench's seed."""
    return np.random.default_rng([seed, sum(ord(c) * 31 ** i for i, c in enumerate(stream)) % (2 ** 32)])


def _door_zones(storey: Storey, rooms: list[Room], grid: GridMap, keep: float):
    """Keep-out zones around the doors and the anchors that must stay reachable (interior doors)."""
    zones, anchors = [], []
    for d in storey.doors:
        zones.append(d.polygon.buffer(keep))
        rect = d.polygon.minimum_rotated_rectangle
        xy = np.asarray(rect.exterior.coords)[:4]
        e1, e2 = xy[1] - xy[0], xy[2] - xy[1]
        short = e1 if np.linalg.norm(e1) < np.linalg.norm(e2) else e2
        n = short / max(np.linalg.norm(short), 1e-9)
        c = np.asarray(d.polygon.centroid.coords[0])
        sides = [point_in_room(rooms, grid, *(c + s * 0.6 * n)) for s in (-1, 1)]
        if all(s >= 0 for s in sides) and sides[0] != sides[1]:
            anchors.append((float(c[0]), float(c[1])))
    return zones, anchors


def _copy_faces(rooms: list[Room]) -> dict[int, list[Face]]:
    return {r.index: [Face(f.room, f.kind, f.neighbour, f.p0.copy(), f.p1.copy(), f.normal.copy(), f.thickness)
                      for f in r.faces if f.kind in (EXTERIOR, PARTITION)] for r in rooms}


def build_scenarios(storey: Storey, cfg: ScenarioConfig, log=print, obstacles=None) -> ScenarioSet:
    """The three worlds and the route. `obstacles(grid)`, if given, returns what the building holds beyond
    its design map (the IFC's furniture, say) on the world's grid: (cells the LiDAR sees at its height,
    cells the robot cannot drive through); S1 starts with them."""
    res = cfg.world_resolution or storey.grid.resolution / 2
    design = storey.grid.resampled(res)
    rooms = find_rooms(storey, design)
    if not rooms:
        raise PlanningError(f"{storey.yaml_path}: no rooms (the sidecar has no usable spaces)")
    s1_grid = design.copy()
    footprint = np.zeros(design.cells.shape, bool)
    if obstacles is not None:
        seen, footprint = obstacles(design)
        s1_grid.cells[seen & (s1_grid.cells == FREE)] = OCCUPIED
    s1_blocked = (design.cells != FREE) | footprint
    s1 = World("S1", s1_grid, s1_blocked)

    # --- S2: wall changes, then furniture.
    s2_grid = s1_grid.copy()
    changes = []
    pairs = partitions.partition_pairs(rooms, min_length=1.5)
    rng = stream_rng(cfg.seed, "walls")
    lo, hi = cfg.shift_range
    shiftable = [p for p in pairs if not p.has_door and p.thickness >= lo + 0.05]
    order = list(rng.permutation(len(shiftable)))
    shifted = [shiftable[i] for i in order[:cfg.shifted_walls]]
    faces = _copy_faces(rooms)
    for p in shifted:
        mag = float(rng.uniform(lo, min(hi, p.thickness - 0.05)))
        offset = mag if rng.random() < 0.5 else -mag
        changes.append(partitions.shift_wall(s2_grid, p, offset))
        # Furniture then stands against the faces where the wall now is.
        for f in faces.get(p.a.room, []) + faces.get(p.b.room, []):
            for g in (p.a, p.b):
                if np.allclose(f.p0, g.p0) and np.allclose(f.p1, g.p1):
                    f.p0 = f.p0 + offset * p.a.normal
                    f.p1 = f.p1 + offset * p.a.normal
    removable = [p for p in pairs if p not in shifted]
    removed = []
    if removable:
        p = removable[int(rng.integers(len(removable)))]
        changes.append(partitions.remove_wall(s2_grid, p))
        removed.append(p)
        for f in faces.get(p.a.room, []) + faces.get(p.b.room, []):
            for g in (p.a, p.b):
                if np.allclose(f.p0, g.p0) and np.allclose(f.p1, g.p1):
                    f.kind = "removed"
        for r in faces:
            faces[r] = [f for f in faces[r] if f.kind != "removed"]
    opens = partitions.open_boundaries(rooms)
    doorway_zone = []
    if opens:
        face = opens[int(rng.integers(len(opens)))]
        ch = partitions.add_partition(s2_grid, face, rng, cfg.added_partition_thickness, cfg.doorway_width)
        changes.append(ch)
        a, b = ch["doorway"]
        mid = face.point((a + b) / 2)
        doorway_zone.append(LineString([face.point(a), face.point(b)]).buffer(cfg.door_keepout))
        doorway_anchor = (float(mid[0]), float(mid[1]))
    else:
        doorway_anchor = None
        log("[bench] note: no open boundary between two rooms: S2 adds no partition")
    for ch in changes:
        ch["rooms"] = [rooms[i].name for i in ch["rooms"]]

    zones, anchors = _door_zones(storey, rooms, design, cfg.door_keepout)
    if doorway_anchor:
        anchors.append(doorway_anchor)
    keepout = unary_union(zones + doorway_zone) if zones or doorway_zone else Point(1e9, 1e9).buffer(0.1)
    rr = cfg.route.robot_radius
    furn = Furnisher(s2_grid, rooms, keepout, anchors, robot_radius=rr, clearance_margin=cfg.route.margin,
                     blocked=footprint | (s2_grid.cells != FREE), section_height=cfg.laser_height,
                     detail_rng=stream_rng(cfg.seed, "furniture-3d"))
    coverage = furniture.furnish_walls(furn, faces, cfg.wall_coverage, stream_rng(cfg.seed, "walls-furniture"))
    furniture.furnish_free(furn, stream_rng(cfg.seed, "free-furniture"))
    s2 = World("S2", s2_grid, furn.blocked, list(furn.pieces), changes, coverage)

    # --- The route, in the free space S1 and S2 share.
    shared_blocked = s1.blocked | s2.blocked
    planner = GridPlanner(shared_blocked, res, design.origin, clearance=rr + cfg.route.margin)
    route = plan_route(planner, rooms, cfg.route, stream_rng(cfg.seed, "route"))

    # --- S3: S2 plus missing partitions and clutter off the route.
    s3_grid = s2_grid.copy()
    s3_changes = list(changes)
    rng3 = stream_rng(cfg.seed, "s3-walls")
    more = [p for p in pairs if p not in shifted and p not in removed]
    order = list(rng3.permutation(len(more)))
    s3_blocked = s2.blocked.copy()
    for i in order[:cfg.s3_removed_partitions]:
        ch = partitions.remove_wall(s3_grid, more[i])
        ch["rooms"] = [rooms[j].name for j in ch["rooms"]]
        s3_changes.append(ch)
    # Cells the removal freed are free for the robot too (footprints stay blocked).
    s3_blocked &= ~((s3_grid.cells == FREE) & (s2_grid.cells != FREE))
    corridor = LineString(np.stack([route.x, route.y], axis=1)).buffer(rr + cfg.route.margin + 0.1)
    keep3 = unary_union([keepout, corridor])
    furn3 = Furnisher(s3_grid, rooms, keep3, anchors, robot_radius=rr, clearance_margin=cfg.route.margin,
                      blocked=s3_blocked, pieces=list(s2.pieces), section_height=cfg.laser_height,
                      detail_rng=stream_rng(cfg.seed, "clutter-3d"))
    n_clutter = furniture.scatter_clutter(furn3, cfg.clutter_density, stream_rng(cfg.seed, "clutter"))
    s3 = World("S3", s3_grid, furn3.blocked, list(furn3.pieces), s3_changes, coverage)
    log(f"[bench] worlds: S2 {len(s2.pieces)} pieces of furniture, {len(changes)} wall changes; "
        f"S3 +{n_clutter} pieces of clutter, {len(s3_changes) - len(changes)} more partitions missing")

    worlds = {"S1": s1, "S2": s2, "S3": s3}
    for w in worlds.values():
        ok, clear, t = check_drivable(route, w.blocked, w.grid, rr)
        if not ok:
            raise PlanningError(f"the route is not drivable in {w.name}: clearance {clear:.3f} m < robot radius "
                                f"{rr} m at t={t:.1f} s")
    return ScenarioSet(storey, design, rooms, worlds, route, planner)
