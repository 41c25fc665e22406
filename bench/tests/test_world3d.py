"""The 3D world model (the IFC's triangles, ray-cast in 3D by simulate_run with the UST-10LX's model): its
scans against an independent ray cast (analytic shapes; numpy on a real storey's mesh), what the world holds
against the IFC, the sweep's stamps, and the synthetic office through the whole bench."""
from __future__ import annotations

import csv
import math
import os
import subprocess

import numpy as np
import pytest
from rosbags.rosbag1 import Reader
from scenario_bench.ifc_world import load_storey_world
from scenario_bench.mesh import GLASS, OPAQUE, TriMesh, prism, read_ply
from scenario_bench.sequences import WorldOptions, generate
from scenario_bench.simulate import SimOptions
from scenario_bench.trajectories import typestore_for
from shapely.geometry import Point, box

BENCH = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARED = os.path.normpath(os.path.join(BENCH, "..", "..", "shared", "data", "ifc"))
SIGMA = 0.02   # the UST-10LX model's range noise


def _yaw(q):
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


def read_scans(bag):
    """Scans with the ground truth and the laser mounting, from the bag alone."""
    scans, truth, mount = [], [], None
    with Reader(bag) as r:
        store = typestore_for(r)
        for conn, _, raw in r.messages():
            m = store.deserialize_ros1(raw, conn.msgtype)
            if conn.topic == "/scan":
                scans.append(m)
            elif conn.topic == "/ground_truth":
                truth.append((m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, m.pose.position.x,
                              m.pose.position.y, _yaw(m.pose.orientation)))
            elif conn.topic == "/tf_static":
                mount = m.transforms[0].transform
    truth = np.array(sorted(truth))
    return scans, truth, mount


def beam_origins(scan, truth, mount):
    """Where each beam of `scan` was measured: the laser pose at stamp + i * time_increment, from the ground
    truth (50 Hz plus every scan stamp) interpolated; (x, y, yaw of the beam) arrays."""
    n = len(scan.ranges)
    t = scan.header.stamp.sec + scan.header.stamp.nanosec * 1e-9 + np.arange(n) * scan.time_increment
    x = np.interp(t, truth[:, 0], truth[:, 1])
    y = np.interp(t, truth[:, 0], truth[:, 2])
    yaw = np.interp(t, truth[:, 0], np.unwrap(truth[:, 3]))
    mx, my, myaw = mount.translation.x, mount.translation.y, _yaw(mount.rotation)
    lx = x + mx * np.cos(yaw) - my * np.sin(yaw)
    ly = y + mx * np.sin(yaw) + my * np.cos(yaw)
    return lx, ly, yaw + myaw + scan.angle_min + np.arange(n) * scan.angle_increment


def mesh_ranges(mesh: TriMesh, ox, oy, z, angles, skip_glass=True):
    """Independent ray cast (Moller-Trumbore in numpy): distance along each horizontal beam to the first
    triangle (glass left out when asked: the beam may pass it); inf without a hit."""
    tri = mesh.triangle_corners()
    if skip_glass:
        tri = tri[mesh.surface != GLASS]
    # Only triangles that span the laser's height can meet a horizontal ray.
    zs = tri[:, :, 2]
    tri = tri[(zs.min(axis=1) <= z) & (zs.max(axis=1) >= z)]
    v0, e1, e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    out = np.full(len(angles), np.inf)
    for k in range(len(angles)):
        d = np.array([math.cos(angles[k]), math.sin(angles[k]), 0.0])
        o = np.array([ox[k], oy[k], z])
        p = np.cross(d, e2)
        det = np.einsum("ij,ij->i", e1, p)
        ok = np.abs(det) > 1e-12
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        s = o - v0
        u = np.einsum("ij,ij->i", s, p) * inv
        q = np.cross(s, e1)
        v = (q @ d) * inv
        t = np.einsum("ij,ij->i", e2, q) * inv
        hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-6)
        if hit.any():
            out[k] = t[hit].min()
    return out


def agreement(scans, truth, mount, expected_fn):
    """Share of returned beams within 3 sigma of the independent ranges, and how many were compared."""
    within = compared = 0
    for scan in scans:
        ox, oy, ang = beam_origins(scan, truth, mount)
        expected = expected_fn(ox, oy, ang)
        r = np.asarray(scan.ranges, float)
        ret = np.isfinite(r) & (r >= scan.range_min) & (r <= scan.range_max)
        ok = ret & np.isfinite(expected)
        compared += int(ok.sum())
        within += int((np.abs(r[ok] - expected[ok]) <= 3 * SIGMA).sum())
    return within / max(compared, 1), compared


def _trajectory(path, pts, speed=0.6, w=0.5):
    """A drive through the points (straight segments, turning on the way), 100 Hz."""
    rows, t = [], 0.0
    for (x0, y0), (x1, y1) in zip(pts[:-1], pts[1:]):
        n = max(2, int(math.hypot(x1 - x0, y1 - y0) / speed * 100))
        for i in range(n):
            f = i / n
            rows.append((t, x0 + f * (x1 - x0), y0 + f * (y1 - y0), math.atan2(y1 - y0, x1 - x0) + w * math.sin(t)))
            t += 0.01
    with open(path, "w") as fh:
        fh.write("t,x,y,yaw\n")
        for r in rows:
            fh.write("%.4f,%.6f,%.6f,%.6f\n" % r)


def test_scans_of_a_box_room_with_a_pillar_agree_with_the_analytic_shapes(workspace, tmp_path):
    room = TriMesh()
    v, t = prism(box(0, 0, 8, 6).exterior.buffer(0.1, join_style="mitre"), 0.0, 2.5)  # a 0.2 m wall around
    room.add(v, t, OPAQUE, "walls")
    pillar = Point(5.0, 3.0).buffer(0.4, 256)
    v, t = prism(pillar, 0.0, 2.5)
    room.add(v, t, OPAQUE, "pillar")
    ply = str(tmp_path / "room.ply")
    room.write_ply(ply)
    traj = str(tmp_path / "traj.csv")
    _trajectory(traj, [(1.0, 1.0), (3.5, 4.5), (7.0, 5.0), (7.0, 1.0)])
    bag = str(tmp_path / "room.bag")
    summary = _simulate_mesh(ply, traj, bag, SimOptions(seed=3))
    assert summary["world_model"] == "mesh" and summary["time_increment"] == pytest.approx(0.025 / 1440, rel=1e-6)
    scans, truth, mount = read_scans(bag)

    def analytic(ox, oy, ang):
        dx, dy = np.cos(ang), np.sin(ang)
        with np.errstate(divide="ignore", invalid="ignore"):
            tx = np.where(dx > 0, (7.9 - ox) / dx, np.where(dx < 0, (0.1 - ox) / dx, np.inf))
            ty = np.where(dy > 0, (5.9 - oy) / dy, np.where(dy < 0, (0.1 - oy) / dy, np.inf))
        r = np.minimum(tx, ty)
        # The pillar: a circle of 0.4 m at (5, 3).
        px, py = ox - 5.0, oy - 3.0
        b = px * dx + py * dy
        disc = b * b - (px * px + py * py - 0.16)
        tp = np.where(disc >= 0, -b - np.sqrt(np.maximum(disc, 0)), np.inf)
        return np.where((tp > 0) & (tp < r), tp, r)
    share, compared = agreement(scans[::4], truth, mount, analytic)
    assert compared > 50 * 900
    assert share >= 0.97, share
    # Not exact: the sensor's noise and its mixed pixels are there.
    assert share < 0.9999


def _simulate_mesh(ply, traj, bag, opts, world_yaml=None):
    from scenario_bench.ros_tools import find_executable
    import json
    cmd = [find_executable("ogm2pgbm", "simulate_run"), "--world-mesh", ply, "--trajectory", traj, "--out", bag,
           "--quiet"] + opts.args()
    if world_yaml:
        cmd += ["--world", world_yaml]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def fzk_3d(storey, tmp_path_factory):
    """The FZK-Haus ground floor's S1 in 3D, 20 s of the route, the UST-10LX model."""
    from conftest import scenario_config
    out = str(tmp_path_factory.mktemp("fzk3d"))
    cfg = scenario_config(1)
    from dataclasses import replace
    cfg.route = replace(cfg.route, duration=20.0)
    scen, seqs = generate(out, storey, ["S1-1"], cfg, SimOptions(seed=2, laser_z=0.3), log=lambda *_: None,
                          world=WorldOptions("ifc3d"))
    return out, scen, seqs


def test_scans_of_a_real_storey_agree_with_an_independent_cast_of_its_ifc_mesh(fzk_3d):
    out, scen, seqs = fzk_3d
    seq = seqs["S1-1"]
    mesh = read_ply(seq.world_mesh)
    scans, truth, mount = read_scans(seq.bag)
    z = scen.storey.floor_z + 0.3
    share, compared = agreement(scans[::20], truth, mount, lambda ox, oy, ang: mesh_ranges(mesh, ox, oy, z, ang))
    assert compared > 30 * 800
    assert share >= 0.97, share


def test_the_world_holds_the_ifcs_furniture_and_glass(tmp_path):
    import ifcopenshell
    import ifcopenshell.util.element as util
    ifc_path = os.path.join(SHARED, "duplex.ifc")
    ifc = ifcopenshell.open(ifc_path)
    storey = next(s for s in ifc.by_type("IfcBuildingStorey") if s.Name == "Level 1")
    def storey_of(e):  # up the spatial structure (furniture sits in spaces, spaces in storeys)
        for _ in range(6):
            e = util.get_container(e) or util.get_aggregate(e)
            if e is None or e.is_a("IfcBuildingStorey"):
                return e
    furniture = {e.id() for e in ifc.by_type("IfcFurnishingElement") if storey_of(e) == storey}
    assert len(furniture) >= 20
    world = load_storey_world(ifc_path, 0.0, str(tmp_path))  # Level 1 is at elevation 0
    assert world.mesh.elements("furniture:") == furniture
    # Glass: the windows reaching the LiDAR's band carry glass triangles (their panes), and so do the glass
    # coffee tables among the furniture (their tops' styles are transparent); walls do not.
    glass_elements = set(np.unique(world.mesh.element[world.mesh.surface == GLASS]).tolist())
    windows = {e.id() for e in ifc.by_type("IfcWindow")}
    assert len(glass_elements & windows) >= 4
    tables = glass_elements - windows
    assert tables <= furniture and all("Table" in ifc.by_id(e).Name for e in tables)
    walls = {e.id() for e in ifc.by_type("IfcWall")}
    assert not (glass_elements & walls)


def test_the_synthetic_office_holds_its_furniture_glass_walls_and_curtain_wall(tmp_path):
    import ifcopenshell
    from scenario_bench.office import write_office
    path = str(tmp_path / "office.ifc")
    lay = write_office(path, 11)
    ifc = ifcopenshell.open(path)
    world = load_storey_world(path, 0.0, str(tmp_path))
    furniture = {e.id() for e in ifc.by_type("IfcFurniture")}
    assert world.mesh.elements("furniture:") == furniture
    glass = {e.id() for e in ifc.by_type("IfcWall") if "glass" in (e.Name or "")} | {e.id() for e in ifc.by_type("IfcPlate")}
    in_world = set(np.unique(world.mesh.element[world.mesh.surface == GLASS]).tolist())
    assert glass <= in_world  # every glass partition and curtain-wall pane is glass for the laser
    assert not ({e.id() for e in ifc.by_type("IfcMember")} & in_world)  # mullions are opaque
    assert lay.corridor_length >= 30.0 and lay.offices_south >= 8
    spaces = {e.LongName for e in ifc.by_type("IfcSpace")}
    assert {"Office", "Corridor", "Open-plan office", "Meeting room", "Stair"} <= spaces


def test_the_synthetic_office_runs_through_the_whole_bench(workspace, tmp_path):
    out = tmp_path / "bench"
    cmd = [os.path.join(BENCH, "run"), "--buildings", "office-7", "--split", "all", "--methods",
           "odometry,graph_localizer", "--scenarios", "S1-1", "--duration", "20", "--out", str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    rows = list(csv.DictReader(open(out / "runs.csv")))
    assert {row["method"] for row in rows} == {"odometry", "graph_localizer"}
    assert all(row["status"] == "ok" and row["building"] == "office-7" for row in rows), rows
    gl = next(row for row in rows if row["method"] == "graph_localizer")
    assert float(gl["rmse_trans_cm"]) < 30.0 and gl["runner"] == "replay"
    md = (out / "results.md").read_text()
    assert "office-7" in md and "## Tracking, pooled over the buildings" in md
    assert (out / "office-7" / "worlds" / "S1.ply").is_file()
