"""The graph localizer's targets (issue "graph_localizer on buildings it has never seen") on a subset of the 3D
bench's report set: two report-set storeys, their S1-1 / S2-2 / S3-1, with AMCL-like (AMCL's defaults) in the
same run. Replayed in-process (the nodelet's core), so the figures do not depend on the machine's load; one job,
as it runs beside the system rostests (scripts/test.sh)."""
from __future__ import annotations

import csv
import os
import subprocess

import numpy as np
import pytest
import yaml

BENCH = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BUILDINGS = "AC90R1-niedriha-V2-2x3/Erdgeschoss,IfcOpenHouse_IFC4/storey0"
RMSE = {"S1": 2.0, "S2": 4.0, "S3": 8.0}        # cm
MAX = {"S1": 15.0, "S2": 25.0, "S3": 40.0}      # cm


@pytest.fixture(scope="module")
def run(workspace, tmp_path_factory):
    out = tmp_path_factory.mktemp("regression3d")
    cmd = [os.path.join(BENCH, "run"), "--split", "report", "--buildings", BUILDINGS, "--office-seeds", "0",
           "--methods", "graph_localizer,amcl_like", "--scenarios", "S1-1,S2-2,S3-1", "--duration", "40",
           "--jobs", "1", "--out", str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=1200)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    with open(out / "runs.csv") as f:
        rows = list(csv.DictReader(f))
    print((out / "results.md").read_text())
    return out, rows


@pytest.fixture(scope="module")
def rows(run):
    return run[1]


def test_the_graph_localizer_meets_its_targets_on_report_set_buildings(rows):
    gl = [r for r in rows if r["method"] == "graph_localizer"]
    assert len(gl) == 6 and all(r["status"] == "ok" for r in gl), gl
    for r in gl:
        scen = r["sequence"][:2]
        where = f"{r['building']} {r['sequence']}"
        assert float(r["rmse_trans_cm"]) <= RMSE[scen], where
        assert float(r["max_trans_cm"]) <= MAX[scen], where
        assert float(r["rmse_rot_deg"]) <= 0.3, where
        if scen in ("S1", "S2"):
            assert float(r["over_20cm_s"]) == 0.0, where
        assert float(r["confidently_wrong_s"]) == 0.0, where
    # Covariance honesty over the subset: the reported 95 % ellipse holds the error at least 90 % of the time.
    # (Here it is conservative: 99.9 %, the map's 2 cm accuracy term against errors of 1-2 cm; the upper
    # bound, 98 %, is not met on such buildings, see the README's report-set table.)
    inside = sum(float(r["inside_95"]) * int(r["estimates"]) for r in gl) / sum(int(r["estimates"]) for r in gl)
    assert inside >= 0.90, inside


def test_the_graph_localizer_is_at_most_half_the_particle_filters_error(rows):
    by = {(r["building"], r["sequence"], r["method"]): r for r in rows}
    for (building, seq, method), r in by.items():
        if method != "graph_localizer":
            continue
        pf = by[(building, seq, "amcl_like")]
        pf_rmse = float(pf["rmse_trans_cm"]) if pf["status"] == "ok" and pf["rmse_trans_cm"] else float("inf")
        assert float(r["rmse_trans_cm"]) <= 0.5 * pf_rmse, (building, seq, r["rmse_trans_cm"], pf_rmse)


def _face_distance(map_yaml, up=5):
    """Distance [m] from each point of a 1/up-cell raster to the map's wall faces (occupied cells next to free
    ones), with the raster's origin and step."""
    import cv2
    m = yaml.safe_load(open(map_yaml))
    img = cv2.imread(os.path.join(os.path.dirname(map_yaml), m["image"]), cv2.IMREAD_UNCHANGED).astype(float)
    p = (255.0 - img) / 255.0
    occupied = np.kron(np.flipud(p > m["occupied_thresh"]), np.ones((up, up), bool))  # row 0 at the origin
    free = np.kron(np.flipud(p < m["free_thresh"]), np.ones((up, up), bool))
    face = occupied & cv2.dilate(free.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    dist = cv2.distanceTransform((~face).astype(np.uint8), cv2.DIST_L2, 5) * m["resolution"] / up
    return dist, m["origin"], m["resolution"] / up, m["resolution"]


def test_the_maps_wall_faces_are_where_the_ifc_puts_them(run):
    """Issue "ifc2ogm: every wall face where the IFC puts it": S1 of two bundled storeys, the true end points
    of the scans (at the ground-truth poses) against the ifc2ogm map. The shift that best aligns them with the
    map's wall faces is within half a cell, and at zero shift the share within 1 cm of a face is at least 95 %
    of the best share. (Faces, not any occupied cell: a shift that pushes end points into walls would count
    as better.) Measured before the grid's phase: best shifts 1.5-2.1 cm, 81-93 % on four of six storeys."""
    from test_world3d import beam_origins, read_scans
    out, _ = run
    for building in BUILDINGS.split(","):
        slug = building.replace("/", "_")
        dist, origin, step, res = _face_distance(str(out / slug / "design" / f"{slug}.yaml"))
        scans, truth, mount = read_scans(str(out / slug / "seq" / "S1-1.bag"))
        pts = []
        for scan in scans[::10]:
            ox, oy, ang = beam_origins(scan, truth, mount)
            r = np.asarray(scan.ranges, float)
            ok = np.isfinite(r) & (r >= scan.range_min) & (r < scan.range_max)
            pts.append(np.c_[ox[ok] + r[ok] * np.cos(ang[ok]), oy[ok] + r[ok] * np.sin(ang[ok])])
        pts = np.vstack(pts)
        share = {}
        for dx in np.arange(-0.05, 0.0501, 0.005):
            for dy in np.arange(-0.05, 0.0501, 0.005):
                c = np.floor((pts[:, 0] + dx - origin[0]) / step).astype(int)
                r = np.floor((pts[:, 1] + dy - origin[1]) / step).astype(int)
                inside = (c >= 0) & (r >= 0) & (c < dist.shape[1]) & (r < dist.shape[0])
                d = np.full(len(pts), np.inf)
                d[inside] = dist[r[inside], c[inside]]
                share[(round(dx, 4), round(dy, 4))] = float(np.mean(d <= 0.01))
        best = max(share, key=share.get)
        zero = share[(0.0, 0.0)]
        print(f"{building}: {len(pts)} end points, best shift ({best[0] * 100:.1f}, {best[1] * 100:.1f}) cm, "
              f"within 1 cm of a face {100 * share[best]:.1f} % there, {100 * zero:.1f} % at zero shift")
        assert np.hypot(*best) <= res / 2 + 1e-9, (building, best)
        assert zero >= 0.95 * share[best], (building, zero, share[best])
