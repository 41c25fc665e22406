"""bench/run end to end on one short sequence: a private ROS master, the real `rosbag play --clock`, the
fake localizer (tests/fake_localizer) through the registry, evo, results.md, runs.csv and the plots."""
from __future__ import annotations

import csv
import os
import subprocess

import pytest

BENCH = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_bench_run_scores_the_fake_localizers_and_records_failures(workspace, tmp_path):
    out = tmp_path / "bench"
    cmd = [os.path.join(BENCH, "run"), "--out", str(out), "--methods-file", os.path.join(BENCH, "tests", "methods_test.yaml"),
           "--scenarios", "S2-2", "--duration", "14", "--runs", "1", "--rate", "2", "--jobs", "2"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    rows = {row["method"]: row for row in csv.DictReader(open(out / "runs.csv"))}
    assert set(rows) == {"odometry", "fake_tracking", "fake_global", "fake_dies"}
    # The known offsets come back through rosbag play -> fake node -> rosbag record -> evo.
    ft = rows["fake_tracking"]
    assert ft["status"] == "ok", ft
    assert float(ft["rmse_trans_cm"]) == pytest.approx(10.0, abs=0.01)
    assert float(ft["rmse_rot_deg"]) == pytest.approx(2.0, abs=0.01)
    assert float(ft["estimate_span"]) > 0.95
    fg = rows["fake_global"]
    assert fg["status"] == "ok" and fg["converged"] == "yes", fg
    assert float(fg["convergence_time_s"]) == pytest.approx(5.0, abs=0.05)
    assert float(fg["rmse_trans_cm"]) == pytest.approx(5.0, abs=0.01)
    # A localizer that dies is a failed run with the reason, not a missing row.
    fd = rows["fake_dies"]
    assert fd["status"] == "failed" and "died" in fd["reason"], fd
    od = rows["odometry"]
    assert od["status"] == "ok" and float(od["rmse_trans_cm"]) > 0.5
    md = (out / "results.md").read_text()
    assert "| fake_tracking | tracking | 10.00 / 2.00 |" in md
    assert "| fake_global | 5.0 s (1/1) |" in md
    assert "**not_installed**: skipped: package no_such_localizer_package is not installed" in md
    assert "fake_dies S2-2 run 0:" in md
    for f in ("plots/translational_error.png", "plots/convergence_time.png", "plots/trajectory_S2-2.png",
              "worlds/worlds.png", "seq/S2-2.bag", "worlds/S2.yaml"):
        assert (out / f).is_file() and (out / f).stat().st_size > 0, f
