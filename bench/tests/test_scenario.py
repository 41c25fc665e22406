"""The scenario generator: the as-built worlds differ from the design as the paper's scenarios require,
the route stays drivable, people walk as specified, and everything is reproducible from the seed."""
from __future__ import annotations

import math
from dataclasses import replace

import cv2
import numpy as np
import pytest
from conftest import scenario_config
from scenario_bench.grid import FREE, OCCUPIED
from scenario_bench.gridplan import GridPlanner
from scenario_bench.people import PeopleConfig, walk_people
from scenario_bench.rooms import EXTERIOR, PARTITION
from scenario_bench.route import plan_route
from scenario_bench.scenario import build_scenarios, stream_rng


def _wall_samples(scen, spacing=0.05):
    """Points on the design's wall faces (not touched by a wall change) with the inward normal."""
    changed = []
    for ch in scen.worlds["S3"].changes:
        line = ch.get("face_a") or ch.get("face")
        changed.append(np.asarray(line))
    out = []
    for room in scen.rooms:
        for f in room.faces:
            if f.kind not in (EXTERIOR, PARTITION) or f.length < 0.5:
                continue
            mid = (f.p0 + f.p1) / 2
            if any(np.linalg.norm(np.cross(np.append(c[1] - c[0], 0), np.append(mid - c[0], 0))) /
                   max(np.linalg.norm(c[1] - c[0]), 1e-9) < 0.4 for c in changed):
                continue  # on a shifted / removed / added wall's line
            for s in np.arange(spacing / 2, f.length, spacing):
                out.append((f.point(s), -f.normal))
    return out


def _hidden_share(world, samples, depth=0.8):
    """Share of wall points in front of which (within `depth` m into the room) the world has an obstacle
    before the wall: what a LiDAR in the room cannot see."""
    hidden = 0
    for p, n in samples:
        for d in np.arange(0.04, depth, world.resolution / 2):
            q = p + d * n
            if world.value_at(q[0], q[1]) == OCCUPIED:
                hidden += 1
                break
    return hidden / len(samples)


def test_s1_is_the_bim(scen):
    assert np.array_equal(scen.worlds["S1"].grid.cells, scen.design.cells)
    assert scen.worlds["S1"].pieces == [] and scen.worlds["S1"].changes == []
    # Drawn finer than the design map, geometry unchanged: every design cell became 2 x 2 world cells.
    assert scen.design.resolution == pytest.approx(scen.storey.grid.resolution / 2)
    assert np.array_equal(scen.design.cells[::2, ::2], scen.storey.grid.cells)


def test_s2_furniture_hides_a_good_part_of_the_walls_and_s3_more(scen):
    samples = _wall_samples(scen)
    assert len(samples) > 500
    share = {w: _hidden_share(scen.worlds[w].grid, samples) for w in ("S1", "S2", "S3")}
    assert share["S1"] == 0.0
    assert share["S2"] >= 0.3, share
    assert share["S3"] >= share["S2"], share
    s2 = scen.worlds["S2"].pieces
    kinds = {p.kind for p in s2}
    assert {"desk", "shelf", "bed", "wardrobe"} <= kinds, kinds
    # Realistic sizes: every footprint between a small plant pot and a double bed.
    for p in s2:
        assert 0.05 <= p.footprint.area <= 4.5, (p.kind, p.footprint.area)


def test_s3_has_heavy_clutter_on_top_of_s2(scen):
    s2, s3 = scen.worlds["S2"], scen.worlds["S3"]
    clutter = [p for p in s3.pieces if p.category == "clutter"]
    floor = sum(r.area for r in scen.rooms)
    assert len(clutter) >= 0.2 * floor, (len(clutter), floor)
    # S3 keeps all of S2's furniture ...
    assert [p.footprint.wkt for p in s2.pieces] == [p.footprint.wkt for p in s3.pieces[:len(s2.pieces)]]
    # ... and more of the floor is occupied, inside the rooms.
    rooms = np.zeros(s2.grid.cells.shape, bool)
    for r in scen.rooms:
        rooms |= r.mask
    extra = ((s3.grid.cells == OCCUPIED) & (s2.grid.cells != OCCUPIED) & rooms).sum() * s3.grid.resolution ** 2
    assert extra >= 3.0, extra
    # Missing partitions: S3 removes more than S2.
    removed = lambda w: sum(c["change"] == "removed" for c in w.changes)  # noqa: E731
    assert removed(s2) == 1 and removed(s3) > removed(s2)


def test_shifted_walls_are_5_to_15_cm_off(scen):
    design, s2 = scen.design, scen.worlds["S2"].grid
    shifted = [c for c in scen.worlds["S2"].changes if c["change"] == "shifted"]
    assert len(shifted) >= 2
    for c in shifted:
        assert 0.05 <= abs(c["offset_m"]) <= 0.15
        p0, p1 = np.asarray(c["face_a"])
        n = np.asarray(c["normal_a"])
        t = (p1 - p0) / np.linalg.norm(p1 - p0)
        measured = []
        for s in np.linspace(0.2, np.linalg.norm(p1 - p0) - 0.2, 9):
            start = p0 + s * t - 0.3 * n  # 30 cm inside room a, looking at the wall

            def reach(grid):
                for d in np.arange(0.0, 1.0, grid.resolution / 4):
                    q = start + d * n
                    if grid.value_at(q[0], q[1]) == OCCUPIED:
                        return d
                return math.nan
            measured.append(reach(s2) - reach(design))
        # The face of room a moved by the offset (within a cell of the world grid).
        assert np.nanmedian(measured) == pytest.approx(c["offset_m"], abs=s2.resolution + 1e-9), (c, measured)


def test_one_partition_added_with_a_doorway_and_one_removed(scen):
    design, s2 = scen.design, scen.worlds["S2"].grid
    changes = scen.worlds["S2"].changes
    assert sum(c["change"] == "added" for c in changes) == 1
    assert sum(c["change"] == "removed" for c in changes) == 1
    added = next(c for c in changes if c["change"] == "added")
    p0, p1 = np.asarray(added["face"])
    t = (p1 - p0) / np.linalg.norm(p1 - p0)
    a, b = added["doorway"]
    along = np.arange(0.05, np.linalg.norm(p1 - p0) - 0.05, 0.05)
    new_wall = [s2.value_at(*(p0 + s * t)) == OCCUPIED and design.value_at(*(p0 + s * t)) == FREE
                for s in along if not (a - 0.05 <= s <= b + 0.05)]
    doorway = [s2.value_at(*(p0 + s * t)) == FREE for s in along if a + 0.05 <= s <= b - 0.05]
    assert np.mean(new_wall) > 0.95 and all(doorway)
    removed = next(c for c in changes if c["change"] == "removed")
    q0, q1 = np.asarray(removed["face_a"])
    n = np.asarray(removed["normal_a"])
    u = (q1 - q0) / np.linalg.norm(q1 - q0)
    s0, s1 = removed["extent"]
    mid_wall = [q0 + s * u + 0.5 * removed["thickness_m"] * n for s in np.linspace(s0 + 0.1, s1 - 0.1, 20)]
    assert all(design.value_at(*p) == OCCUPIED for p in mid_wall)
    assert all(s2.value_at(*p) == FREE for p in mid_wall)


def test_the_route_is_drivable_in_every_world_and_visits_the_rooms(scen):
    route = scen.route
    radius = 0.25
    for name, w in scen.worlds.items():
        dist = cv2.distanceTransform((~w.blocked).astype(np.uint8), cv2.DIST_L2, 5) * w.grid.resolution
        c, r = w.grid.to_cell(route.x, route.y)
        clearance = dist[np.floor(r).astype(int), np.floor(c).astype(int)]
        assert clearance.min() >= radius, (name, clearance.min())
        # The LiDAR (0.2 m ahead) stands in free space too.
        lx, ly = route.x + 0.2 * np.cos(route.yaw), route.y + 0.2 * np.sin(route.yaw)
        assert all(w.grid.value_at(x, y) == FREE for x, y in zip(lx[::10], ly[::10])), name
    # The tour goes through every room. The tests' 60 s cut of it may end before the last room (the bench's
    # sequences are 150 s): the rooms it enters are the full tour's first ones, in the same order.
    cfg = scenario_config(1)
    planner = GridPlanner(scen.worlds["S1"].blocked | scen.worlds["S2"].blocked, scen.worlds["S1"].grid.resolution,
                          scen.worlds["S1"].grid.origin, clearance=cfg.route.robot_radius + cfg.route.margin)
    tour = plan_route(planner, scen.rooms, replace(cfg.route, duration=150.0), stream_rng(cfg.seed, "route"))
    assert set(tour.rooms_visited) == {r.name for r in scen.rooms}
    assert route.rooms_visited == tour.rooms_visited[:len(route.rooms_visited)]
    assert len(route.rooms_visited) >= len(scen.rooms) - 1
    assert route.duration == pytest.approx(60.0, abs=0.02)
    v = route.speeds()
    dt = np.diff(route.t)
    assert v.max() <= 1.0 + 1e-6 and 0.4 <= v.mean() <= 1.0
    assert np.abs(np.diff(v) / dt[1:]).max() <= 0.7          # accelerations of a real base
    assert np.abs(route.turn_rates()).max() <= 1.2 + 1e-6     # smooth turns


def test_the_same_seed_gives_the_same_worlds_and_another_seed_others(storey, scen):
    again = build_scenarios(storey, scenario_config(1), log=lambda *_: None)
    for name in scen.worlds:
        assert np.array_equal(again.worlds[name].grid.cells, scen.worlds[name].grid.cells), name
    assert np.array_equal(again.route.x, scen.route.x)
    other = build_scenarios(storey, scenario_config(2), log=lambda *_: None)
    assert not np.array_equal(other.worlds["S2"].grid.cells, scen.worlds["S2"].grid.cells)
    assert not np.array_equal(other.route.x, scen.route.x)
    assert np.array_equal(other.worlds["S1"].grid.cells, scen.worlds["S1"].grid.cells)


@pytest.mark.parametrize("world,speeds", [("S2", (1.0, 1.4)), ("S3", (1.5, 2.0))])
def test_people_walk_between_rooms_at_walking_speed_and_keep_clear_of_the_robot(scen, world, speeds):
    w = scen.worlds[world]
    cfg = PeopleConfig(speed=speeds)
    people = walk_people(w.blocked, w.grid, scen.rooms, scen.route, cfg, np.random.default_rng(3))
    assert len(np.unique(people["id"])) >= 2
    for pid in np.unique(people["id"]):
        m = people["id"] == pid
        x, y, t = people["x"][m], people["y"][m], people["t"][m]
        v = np.hypot(np.diff(x), np.diff(y)) / np.diff(t)
        walking = v[v > 0.3]
        assert len(walking) > 0.3 * len(v)
        assert np.median(walking) == pytest.approx(np.mean(speeds), abs=0.3)
        rooms = {next((r.index for r in scen.rooms if r.mask[int(rr), int(cc)]), -1)
                 for cc, rr in zip(*w.grid.to_cell(x[::20], y[::20]))}
        assert len(rooms - {-1}) >= 2  # they go from room to room
        # Never inside an obstacle.
        assert all(w.grid.value_at(a, b) == FREE for a, b in zip(x[::5], y[::5]))
    # Discs of 0.25 m keep clear of the robot's 0.25 m: they step aside; one cornered in a passage may touch
    # the robot briefly, never deeply.
    gaps = np.array([math.hypot(x - rx, y - ry) for t, x, y in zip(people["t"], people["x"], people["y"])
                     for rx, ry, _ in [scen.route.pose_at(t)]])
    assert gaps.min() >= 0.4
    assert np.mean(gaps < 0.5) <= 0.005


def test_a_storey_of_one_room_gets_a_tour_inside_it(scen):
    # A single-room house (IfcOpenHouse) or an attic: the tour drives between the room's own goals.
    cfg = scenario_config(1)
    big = max(scen.rooms, key=lambda r: r.area)
    world = scen.worlds["S1"]
    planner = GridPlanner(world.blocked | ~big.mask, world.grid.resolution, world.grid.origin,
                          clearance=cfg.route.robot_radius + cfg.route.margin)
    room = replace(big, index=0, faces=[])
    tour = plan_route(planner, [room], replace(cfg.route, duration=30.0), stream_rng(cfg.seed, "route"))
    assert tour.duration == pytest.approx(30.0, abs=0.02)
    assert tour.length > 10.0, tour.length
    assert tour.rooms_visited == [big.name]
