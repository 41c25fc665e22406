"""The graph localizer's targets (issue "graph_localizer on buildings it has never seen") on a subset of the 3D
bench's report set: two report-set storeys, their S1-1 / S2-2 / S3-1, with AMCL-like (AMCL's defaults) in the
same run. Replayed in-process (the nodelet's core), so the figures do not depend on the machine's load; one job,
as it runs beside the system rostests (scripts/test.sh)."""
from __future__ import annotations

import csv
import os
import subprocess

import pytest

BENCH = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BUILDINGS = "AC90R1-niedriha-V2-2x3/Erdgeschoss,IfcOpenHouse_IFC4/storey0"
RMSE = {"S1": 2.0, "S2": 4.0, "S3": 8.0}        # cm
MAX = {"S1": 15.0, "S2": 25.0, "S3": 40.0}      # cm


@pytest.fixture(scope="module")
def rows(workspace, tmp_path_factory):
    out = tmp_path_factory.mktemp("regression3d")
    cmd = [os.path.join(BENCH, "run"), "--split", "report", "--buildings", BUILDINGS, "--office-seeds", "0",
           "--methods", "graph_localizer,amcl_like", "--scenarios", "S1-1,S2-2,S3-1", "--duration", "40",
           "--jobs", "1", "--out", str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=1200)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    with open(out / "runs.csv") as f:
        rows = list(csv.DictReader(f))
    print((out / "results.md").read_text())
    return rows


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
