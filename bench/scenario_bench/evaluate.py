"""Runs one method on one sequence once and turns what it estimated into a row of runs.csv. A run that
fails (a node died, no estimate) becomes a row with status 'failed' and the reason, never nothing."""
from __future__ import annotations

import math
import os
import subprocess
import time
from dataclasses import asdict, dataclass

import numpy as np

from .methods import Method, expand
from .metrics import PoseErrors, global_stats, pose_errors, tracking_stats  # noqa: F401
from .ros_session import run_session
from .trajectories import (Traj2D, TrajectoryError, odometry_estimate, read_estimates_csv, read_pose_covariance,
                           read_topic, tf_estimate)


@dataclass
class RunRow:
    method: str
    kind: str
    sequence: str
    run: int
    building: str = ""
    status: str = "ok"            # ok | failed
    reason: str = ""
    rmse_trans_cm: float = math.nan
    rmse_rot_deg: float = math.nan
    mean_trans_cm: float = math.nan
    max_trans_cm: float = math.nan
    lost_share: float = math.nan
    estimates: int = 0
    estimate_span: float = math.nan    # share of the sequence between the first and the last estimate
    converged: str = ""                # global methods: yes | no
    convergence_time_s: float = math.nan
    p95_trans_cm: float = math.nan
    over_10cm_s: float = math.nan      # seconds more than 10 cm off
    over_20cm_s: float = math.nan
    inside_95: float = math.nan        # share of estimates inside their reported 95 % ellipse
    confidently_wrong_s: float = math.nan  # seconds > 10 cm off with a reported sigma < 2 cm
    handoff_time_s: float = math.nan   # GMCL: the first hand-off, from the sequence start
    handoff_error_m: float = math.nan  # ... and how far off it was
    runner: str = ""                   # ros | replay
    wall_s: float = math.nan
    play_s: float = math.nan

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass
class RunOutput:
    row: RunRow
    errors: PoseErrors | None = None
    estimate: Traj2D | None = None


def _estimate(method: Method, est_bag: str, sequence_bag: str) -> Traj2D:
    if method.estimate_topic:
        est = read_topic(est_bag, method.estimate_topic)
        cov = read_pose_covariance(est_bag, method.estimate_topic)
        if cov is not None and len(cov) == len(est):
            est.cov = cov
        return est
    return tf_estimate(est_bag, sequence_bag, method.estimate_tf[0], method.estimate_tf[1], method.tf_time_offset)


def score(row: RunRow, method: Method, truth: Traj2D, estimate: Traj2D) -> PoseErrors:
    """Fills the row's metrics from an estimate."""
    err = pose_errors(truth, estimate)
    t0, t1 = float(truth.t[0]), float(truth.t[-1])
    row.estimates = len(err.t)
    if len(err.t) == 0:
        row.status, row.reason = "failed", "no estimate within the sequence's time span"
        return err
    row.estimate_span = float((err.t[-1] - err.t[0]) / (t1 - t0))
    if method.kind == "global":
        g = global_stats(err, t0, t1)
        row.converged = "yes" if g.converged else "no"
        if g.convergence_time_s is not None:
            row.convergence_time_s = g.convergence_time_s
        stats = g.tracking
    else:
        stats = tracking_stats(err)
        # A tracker whose output stops early did not track the sequence.
        if err.t[-1] < t0 + 0.95 * (t1 - t0):
            row.status = "failed"
            row.reason = f"estimates stop at {err.t[-1] - t0:.1f} s of {t1 - t0:.1f} s"
    if stats is not None:
        row.rmse_trans_cm = stats.rmse_trans_cm
        row.rmse_rot_deg = stats.rmse_rot_deg
        row.mean_trans_cm = stats.mean_trans_cm
        row.max_trans_cm = stats.max_trans_cm
        row.lost_share = stats.lost_share
        row.p95_trans_cm = stats.p95_trans_cm
        row.over_10cm_s = stats.over_10cm_s
        row.over_20cm_s = stats.over_20cm_s
        row.inside_95 = stats.inside_95
        row.confidently_wrong_s = stats.confidently_wrong_s
    if estimate.handoff is not None and estimate.handoff.any():
        i = int(np.nonzero(estimate.handoff)[0][0])
        row.handoff_time_s = float(estimate.t[i] - t0)
        ref = truth.at(np.array([estimate.t[i]]))
        row.handoff_error_m = float(math.hypot(estimate.x[i] - ref.x[0], estimate.y[i] - ref.y[0]))
    return err


def _replay(method: Method, sequence, row: RunRow, values: dict, work_dir: str, truth: Traj2D, log) -> RunOutput:
    """The method's in-process replay on the sequence's bag (no ROS master, as fast as one core allows)."""
    os.makedirs(work_dir, exist_ok=True)
    estimates = os.path.join(work_dir, "estimates.csv")
    if os.path.exists(estimates):
        os.remove(estimates)
    values = dict(values, bag=sequence.bag, estimates=estimates)
    cmd = method.replay_command(values)
    t0 = time.monotonic()
    duration = float(truth.t[-1] - truth.t[0])
    try:
        with open(os.path.join(work_dir, "replay.log"), "w") as logf:
            r = subprocess.run(cmd, stdout=logf, stderr=subprocess.STDOUT, timeout=120.0 + 20.0 * duration)
    except subprocess.TimeoutExpired:
        row.status, row.reason = "failed", f"the replay did not finish within {120 + 20 * duration:.0f} s"
        row.wall_s = time.monotonic() - t0
        return RunOutput(row)
    row.wall_s = time.monotonic() - t0
    # Exit code 3 of graph_localizer_replay: never tracking (still a result: no estimate).
    if r.returncode not in (0, 3) or not os.path.isfile(estimates):
        with open(os.path.join(work_dir, "replay.log")) as f:
            tail = f.read().strip().splitlines()[-3:]
        row.status, row.reason = "failed", f"replay exit code {r.returncode}: {' / '.join(tail)}"
        return RunOutput(row)
    try:
        est = read_estimates_csv(estimates)
    except TrajectoryError as e:
        row.status, row.reason = "failed", f"no estimate: {e}"
        return RunOutput(row)
    err = score(row, method, truth, est)
    return RunOutput(row, err, est)


def run_once(method: Method, sequence, run: int, values: dict, work_dir: str, rate: float, log=print,
             runner: str = "ros") -> RunOutput:
    """One run: offline estimators from the bag, others by `runner`: "replay" (their in-process replay, if
    the registry gives one) or "ros" (the launch file, rosbag play --clock)."""
    row = RunRow(method.name, method.kind, sequence.name, run, building=values.get("building", ""))
    t0 = time.monotonic()
    try:
        truth = read_topic(sequence.bag, "/ground_truth")
    except TrajectoryError as e:
        row.status, row.reason = "failed", str(e)
        return RunOutput(row)
    if method.kind == "offline":
        try:
            est = odometry_estimate(sequence.bag)
        except TrajectoryError as e:
            row.status, row.reason = "failed", str(e)
            return RunOutput(row)
        err = score(row, method, truth, est)
        row.wall_s = time.monotonic() - t0
        return RunOutput(row, err, est)
    if runner == "replay" and method.replay:
        row.runner = "replay"
        return _replay(method, sequence, row, values, work_dir, truth, log)
    row.runner = "ros"
    duration = float(truth.t[-1] - truth.t[0])
    session = run_session(method, method.launch_command(values), sequence.bag, duration, work_dir, rate,
                          [expand(p, values) for p in method.package_path], log)
    row.wall_s, row.play_s = session.wall_s, session.play_s
    est = None
    err = None
    try:
        est = _estimate(method, session.estimate_bag, sequence.bag) if os.path.isfile(session.estimate_bag) else None
    except TrajectoryError as e:
        if session.ok:
            row.status, row.reason = "failed", f"no estimate recorded: {e}"
    if est is not None:
        err = score(row, method, truth, est)
    elif session.ok and row.status == "ok":
        row.status, row.reason = "failed", "no estimate recorded"
    if not session.ok:
        row.status, row.reason = "failed", session.reason
    return RunOutput(row, err, est)


def save_output(out: RunOutput, path: str) -> None:
    """Errors and estimate of a run, for the plots."""
    os.makedirs(os.path.dirname(path), exist_ok=True)
    data = {}
    if out.errors is not None:
        data.update(err_t=out.errors.t, err_trans=out.errors.trans, err_rot=out.errors.rot)
    if out.estimate is not None:
        data.update(est_t=out.estimate.t, est_x=out.estimate.x, est_y=out.estimate.y, est_yaw=out.estimate.yaw)
    np.savez_compressed(path, **data)
