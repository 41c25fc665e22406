"""The evaluator's metrics on constructed cases: RMSE 0 for the truth, the known RMSE for known offsets,
convergence as defined, the dead-reckoning and tf-composed estimates."""
from __future__ import annotations

import math

import numpy as np
import pytest
import rosbag
import rospy
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import Odometry
from scenario_bench.metrics import (CONVERGED_FOR, CONVERGED_WITHIN, convergence_time, evo_rmse, global_stats,
                                    pose_errors, tracking_stats)
from scenario_bench.trajectories import Traj2D, odometry_estimate, read_topic, tf_estimate
from tf2_msgs.msg import TFMessage


def truth(duration=60.0, rate=80.0):
    """A wavy drive at about 1 m/s with turning heading."""
    t = 1.7e9 + np.arange(0.0, duration, 1.0 / rate)
    s = t - t[0]
    x = 2.0 + 3.0 * np.cos(0.2 * s)
    y = 1.0 + 2.0 * np.sin(0.3 * s)
    yaw = np.remainder(0.2 * s + math.pi, 2 * math.pi) - math.pi
    return Traj2D(t, x, y, yaw)


def shifted(g: Traj2D, dx=0.0, dy=0.0, dyaw=0.0, every=1) -> Traj2D:
    sel = slice(None, None, every)
    return Traj2D(g.t[sel], g.x[sel] + dx, g.y[sel] + dy, np.remainder(g.yaw[sel] + dyaw + math.pi, 2 * math.pi) - math.pi)


def test_the_truth_as_estimate_scores_zero():
    g = truth()
    s = tracking_stats(pose_errors(g, g))
    assert s.rmse_trans_cm == pytest.approx(0.0, abs=1e-9)
    assert s.rmse_rot_deg == pytest.approx(0.0, abs=1e-5)
    assert evo_rmse(g, g) == (pytest.approx(0.0, abs=1e-9), pytest.approx(0.0, abs=1e-5))


def test_a_known_offset_gives_its_rmse():
    g = truth()
    # 6 cm east and 8 cm north: 10 cm; 2 degrees of heading; estimates at a quarter of the truth's rate.
    est = shifted(g, 0.06, 0.08, math.radians(2.0), every=4)
    s = tracking_stats(pose_errors(g, est))
    assert s.rmse_trans_cm == pytest.approx(10.0, abs=1e-6)
    assert s.rmse_rot_deg == pytest.approx(2.0, abs=1e-4)
    assert s.estimates == len(est.t)
    t_rmse, r_rmse = evo_rmse(g, est)
    assert t_rmse == pytest.approx(0.10, abs=1e-8) and r_rmse == pytest.approx(2.0, abs=1e-4)
    # A varying offset: a sinusoid of amplitude A has an RMS of A / sqrt(2).
    a = 0.3
    wob = Traj2D(g.t, g.x + a * np.sin(2 * math.pi * (g.t - g.t[0]) / 10.0), g.y.copy(), g.yaw.copy())
    assert tracking_stats(pose_errors(g, wob)).rmse_trans_cm == pytest.approx(100 * a / math.sqrt(2), rel=1e-3)


def test_estimates_between_truth_samples_are_compared_with_the_interpolated_truth():
    g = truth()
    mid = g.at(g.t[:-1] + 0.4 / 80.0)  # between two truth samples
    assert tracking_stats(pose_errors(g, mid)).rmse_trans_cm < 0.01
    outside = Traj2D(g.t - 100.0, g.x, g.y, g.yaw)  # before the sequence: not scored
    assert len(pose_errors(g, outside).t) == 0


def test_convergence_time_is_the_first_time_the_error_stays_below_half_a_metre_for_two_seconds():
    t = np.arange(0.0, 60.0, 0.2)
    err = np.full(len(t), 3.0)
    err[t >= 10.0] = 0.1
    assert convergence_time(t, err) == pytest.approx(10.0)
    # A blip below the threshold that does not last 2 s does not count.
    err2 = err.copy()
    err2[(t >= 4.0) & (t < 5.6)] = 0.2
    assert convergence_time(t, err2) == pytest.approx(10.0)
    # Exactly at the threshold is not within it.
    err3 = err.copy()
    err3[(t >= 10.0) & (t < 11.0)] = CONVERGED_WITHIN
    assert convergence_time(t, err3) == pytest.approx(11.0)
    # Below for long enough, then lost again: converged at the first time (the loss shows in the RMSE).
    err4 = err.copy()
    err4[t >= 30.0] = 2.0
    assert convergence_time(t, err4) == pytest.approx(10.0)
    # Converging in the last two seconds cannot be confirmed.
    err5 = np.full(len(t), 3.0)
    err5[t >= 58.5] = 0.1
    assert convergence_time(t, err5) is None
    assert CONVERGED_FOR == 2.0


def test_global_localization_fails_after_95_percent_and_is_scored_after_convergence():
    g = truth(duration=100.0)
    start, end = g.t[0], g.t[-1]
    est = shifted(g, 0.1, 0.0, 0.0, every=8)
    late = np.where(est.t - start < 96.0, 3.0, 0.0)
    lost = Traj2D(est.t, est.x + late, est.y, est.yaw)
    s = global_stats(pose_errors(g, lost), start, end)
    assert not s.converged and s.tracking is None  # converged at 96 s > 95 % of 99.99 s
    early = np.where(est.t - start < 20.0, 3.0, 0.0)
    found = Traj2D(est.t, est.x + early, est.y, est.yaw)
    s = global_stats(pose_errors(g, found), start, end)
    assert s.converged and s.convergence_time_s == pytest.approx(20.0, abs=0.1)
    assert s.tracking.rmse_trans_cm == pytest.approx(10.0, abs=1e-6)  # the 3 m before do not count


def _write_bag(path, gt: Traj2D, odom: Traj2D | None = None, map_to_odom=None):
    from geometry_msgs.msg import PoseStamped
    with rosbag.Bag(path, "w") as b:
        for i in range(len(gt)):
            p = PoseStamped()
            p.header.stamp = rospy.Time.from_sec(gt.t[i])
            p.header.frame_id = "map"
            p.pose.position.x, p.pose.position.y = gt.x[i], gt.y[i]
            p.pose.orientation.z, p.pose.orientation.w = math.sin(gt.yaw[i] / 2), math.cos(gt.yaw[i] / 2)
            b.write("/ground_truth", p, p.header.stamp)
        if odom is not None:
            for i in range(len(odom)):
                o = Odometry()
                o.header.stamp = rospy.Time.from_sec(odom.t[i])
                o.header.frame_id, o.child_frame_id = "odom", "base_link"
                o.pose.pose.position.x, o.pose.pose.position.y = odom.x[i], odom.y[i]
                o.pose.pose.orientation.z, o.pose.pose.orientation.w = math.sin(odom.yaw[i] / 2), math.cos(odom.yaw[i] / 2)
                b.write("/odom", o, o.header.stamp)
        if map_to_odom is not None:
            for (t, x, y, yaw) in map_to_odom:
                tr = TransformStamped()
                tr.header.stamp = rospy.Time.from_sec(t)
                tr.header.frame_id, tr.child_frame_id = "map", "odom"
                tr.transform.translation.x, tr.transform.translation.y = x, y
                tr.transform.rotation.z, tr.transform.rotation.w = math.sin(yaw / 2), math.cos(yaw / 2)
                b.write("/tf", TFMessage([tr]), tr.header.stamp)


def _relative(g: Traj2D, x0, y0, yaw0) -> Traj2D:
    """g seen from the pose (x0, y0, yaw0): what an exact odometry started there reports."""
    c, s = math.cos(yaw0), math.sin(yaw0)
    dx, dy = g.x - x0, g.y - y0
    return Traj2D(g.t, c * dx + s * dy, -s * dx + c * dy, np.remainder(g.yaw - yaw0 + math.pi, 2 * math.pi) - math.pi)


def test_dead_reckoning_is_anchored_at_the_first_true_pose(tmp_path):
    g = truth(duration=20.0)
    # Odometry that starts at zero wherever the robot is, and overestimates distances by 1 %.
    exact = _relative(g, g.x[0], g.y[0], g.yaw[0])
    odom = Traj2D(exact.t, 1.01 * exact.x, 1.01 * exact.y, exact.yaw)
    bag = str(tmp_path / "seq.bag")
    _write_bag(bag, g, odom)
    est = odometry_estimate(bag)
    err = pose_errors(read_topic(bag, "/ground_truth"), est)
    assert est.x[0] == pytest.approx(g.x[0]) and est.yaw[0] == pytest.approx(g.yaw[0])
    assert err.trans[0] == pytest.approx(0.0, abs=1e-9)
    # The error is 1 % of the distance from the start, wherever the robot is.
    assert err.trans[-1] == pytest.approx(0.01 * math.hypot(exact.x[-1], exact.y[-1]), rel=1e-6)


def test_a_tf_estimate_is_map_to_odom_composed_with_the_odometry(tmp_path):
    g = truth(duration=20.0)
    # The odom frame sits at (1, -2, 30 deg) in the map; the localizer publishes map -> odom 0.1 m off in y,
    # dated 0.1 s ahead (transform_tolerance).
    ox, oy, oyaw = 1.0, -2.0, math.radians(30.0)
    odom = _relative(g, ox, oy, oyaw)
    m2o = [(t + 0.1, ox, oy + 0.1, oyaw) for t in g.t[::8]]
    bag = str(tmp_path / "seq.bag")
    _write_bag(bag, g, odom, m2o)
    est = tf_estimate(bag, bag, "map", "odom", time_offset=0.1)
    s = tracking_stats(pose_errors(read_topic(bag, "/ground_truth"), est))
    assert s.rmse_trans_cm == pytest.approx(10.0, abs=1e-3)
    assert s.rmse_rot_deg == pytest.approx(0.0, abs=1e-3)
