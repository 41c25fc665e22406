"""Planar trajectories read from bags (ground truth, odometry, estimates), interpolated and composed."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from evo.core.trajectory import PoseTrajectory3D
from evo.tools import file_interface
from rosbags.rosbag1 import Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore


class TrajectoryError(Exception):
    pass


@dataclass
class Traj2D:
    t: np.ndarray    # s (sim time)
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    cov: np.ndarray | None = None      # (N, 3, 3) reported covariance of x, y, yaw, when the estimate has one
    handoff: np.ndarray | None = None  # (N,) bool: a hand-off went out with this estimate (GMCL)

    def __len__(self):
        return len(self.t)

    @staticmethod
    def from_evo(traj: PoseTrajectory3D) -> "Traj2D":
        q = traj.orientations_quat_wxyz
        yaw = np.arctan2(2 * (q[:, 0] * q[:, 3] + q[:, 1] * q[:, 2]), 1 - 2 * (q[:, 2] ** 2 + q[:, 3] ** 2))
        order = np.argsort(traj.timestamps, kind="stable")
        return Traj2D(traj.timestamps[order], traj.positions_xyz[order, 0], traj.positions_xyz[order, 1], yaw[order])

    def to_evo(self) -> PoseTrajectory3D:
        xyz = np.stack([self.x, self.y, np.zeros(len(self))], axis=1)
        quat = np.stack([np.cos(self.yaw / 2), np.zeros(len(self)), np.zeros(len(self)), np.sin(self.yaw / 2)], axis=1)
        return PoseTrajectory3D(positions_xyz=xyz, orientations_quat_wxyz=quat, timestamps=self.t.copy())

    def select(self, mask) -> "Traj2D":
        return Traj2D(self.t[mask], self.x[mask], self.y[mask], self.yaw[mask],
                      None if self.cov is None else self.cov[mask],
                      None if self.handoff is None else self.handoff[mask])

    def at(self, times: np.ndarray) -> "Traj2D":
        """Interpolated at `times` (which must lie within the trajectory's span): position linearly,
        heading along the shorter arc."""
        times = np.asarray(times, float)
        i = np.clip(np.searchsorted(self.t, times, side="right") - 1, 0, len(self.t) - 2)
        dt = self.t[i + 1] - self.t[i]
        f = np.where(dt > 0, (times - self.t[i]) / np.where(dt > 0, dt, 1), 0.0)
        f = np.clip(f, 0.0, 1.0)
        dyaw = np.remainder(self.yaw[i + 1] - self.yaw[i] + math.pi, 2 * math.pi) - math.pi
        return Traj2D(times, self.x[i] + f * (self.x[i + 1] - self.x[i]), self.y[i] + f * (self.y[i + 1] - self.y[i]),
                      wrap(self.yaw[i] + f * dyaw))

    def within(self, other: "Traj2D") -> "Traj2D":
        """The samples whose times lie within `other`'s span."""
        return self.select((self.t >= other.t[0]) & (self.t <= other.t[-1]))


def wrap(a):
    return np.remainder(np.asarray(a) + math.pi, 2 * math.pi) - math.pi


def compose(a: Traj2D, b: Traj2D) -> Traj2D:
    """a ⊕ b sample by sample (same length)."""
    c, s = np.cos(a.yaw), np.sin(a.yaw)
    return Traj2D(a.t, a.x + c * b.x - s * b.y, a.y + s * b.x + c * b.y, wrap(a.yaw + b.yaw))


def read_topic(bag: str, topic: str) -> Traj2D:
    """A pose topic (PoseStamped, PoseWithCovarianceStamped, Odometry, ...) by header stamps."""
    try:
        with Reader(bag) as reader:
            traj = file_interface.read_bag_trajectory(reader, topic)
    except file_interface.FileInterfaceException as e:
        raise TrajectoryError(f"{bag}: {topic}: {e}") from None
    except Exception as e:  # a truncated or unreadable bag
        raise TrajectoryError(f"{bag}: cannot read {topic}: {e}") from None
    if traj.num_poses == 0:
        raise TrajectoryError(f"{bag}: no messages on {topic}")
    return Traj2D.from_evo(traj)


def read_estimates_csv(path: str) -> Traj2D:
    """The estimates a replay tool wrote (graph_localizer_replay / gmcl_replay --estimates): stamp, x, y, yaw,
    the covariance's six entries and, from GMCL, the hand-off flag; a `run` column keeps run 0."""
    import csv
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        raise TrajectoryError(f"{path}: cannot read the estimates: {e.strerror}") from None
    if rows and "run" in rows[0]:
        rows = [r for r in rows if r["run"] == "0"]
    if not rows:
        raise TrajectoryError(f"{path}: no estimates")
    try:
        a = {k: np.array([float(r[k]) for r in rows]) for k in ("stamp", "x", "y", "yaw", "cov_xx", "cov_xy",
                                                                "cov_xa", "cov_yy", "cov_ya", "cov_aa")}
    except (KeyError, ValueError) as e:
        raise TrajectoryError(f"{path}: not an estimates file ({e})") from None
    cov = np.empty((len(rows), 3, 3))
    for (i, j), k in {(0, 0): "cov_xx", (0, 1): "cov_xy", (0, 2): "cov_xa", (1, 1): "cov_yy", (1, 2): "cov_ya",
                      (2, 2): "cov_aa"}.items():
        cov[:, i, j] = cov[:, j, i] = a[k]
    handoff = np.array([r.get("handoff", "0") in ("1", "true") for r in rows]) if "handoff" in rows[0] else None
    order = np.argsort(a["stamp"], kind="stable")
    return Traj2D(a["stamp"][order], a["x"][order], a["y"][order], a["yaw"][order], cov[order],
                  None if handoff is None else handoff[order])


def read_pose_covariance(bag: str, topic: str) -> np.ndarray | None:
    """(N, 3, 3) covariances of a PoseWithCovarianceStamped topic in stamp order, or None for other types."""
    out, stamps = [], []
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        if not conns or conns[0].msgtype != "geometry_msgs/msg/PoseWithCovarianceStamped":
            return None
        store = typestore_for(reader)
        for conn, _, raw in reader.messages(connections=conns):
            msg = store.deserialize_ros1(raw, conn.msgtype)
            c = np.asarray(msg.pose.covariance, float).reshape(6, 6)
            idx = [0, 1, 5]
            out.append(c[np.ix_(idx, idx)])
            stamps.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
    if not out:
        return None
    return np.asarray(out)[np.argsort(stamps, kind="stable")]


def typestore_for(reader: Reader):
    """A ROS 1 type store that knows every message type in the bag (from the bag's own definitions: the
    stock store lacks e.g. tf2_msgs)."""
    store = get_typestore(Stores.ROS1_NOETIC)
    for c in reader.connections:
        if c.msgtype not in store.fielddefs and c.msgdef is not None:
            store.register(get_types_from_msg(c.msgdef.data, c.msgtype))
    return store


def read_tf(bag: str, parent: str, child: str) -> Traj2D:
    """Every transform parent -> child published on /tf, by header stamp."""
    t, x, y, yaw = [], [], [], []
    try:
        with Reader(bag) as reader:
            store = typestore_for(reader)
            conns = [c for c in reader.connections if c.topic == "/tf"]
            for conn, _, raw in reader.messages(connections=conns):
                msg = store.deserialize_ros1(raw, conn.msgtype)
                for tr in msg.transforms:
                    if tr.header.frame_id.lstrip("/") == parent and tr.child_frame_id.lstrip("/") == child:
                        q = tr.transform.rotation
                        t.append(tr.header.stamp.sec + tr.header.stamp.nanosec * 1e-9)
                        x.append(tr.transform.translation.x)
                        y.append(tr.transform.translation.y)
                        yaw.append(math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z)))
    except Exception as e:
        raise TrajectoryError(f"{bag}: cannot read /tf: {e}") from None
    if not t:
        raise TrajectoryError(f"{bag}: no transform {parent} -> {child} on /tf")
    order = np.argsort(t, kind="stable")
    return Traj2D(*(np.asarray(v)[order] for v in (t, x, y, yaw)))


def tf_estimate(estimate_bag: str, sequence_bag: str, parent: str = "map", odom: str = "odom",
                time_offset: float = 0.0) -> Traj2D:
    """map -> base_link from a localizer's map -> odom transforms composed with the run's odometry.

    `time_offset` is subtracted from the stamps first: AMCL-style nodes date map -> odom ahead by their
    transform_tolerance while computing it from the scan at the undated time."""
    m2o = read_tf(estimate_bag, parent, odom)
    m2o.t = m2o.t - time_offset
    o2b = read_topic(sequence_bag, "/odom")
    m2o = m2o.within(o2b)
    if len(m2o) == 0:
        raise TrajectoryError(f"{estimate_bag}: no {parent} -> {odom} transform within the run")
    return compose(m2o, o2b.at(m2o.t))


def odometry_estimate(sequence_bag: str) -> Traj2D:
    """Dead reckoning: the odometry anchored at the first ground-truth pose."""
    gt = read_topic(sequence_bag, "/ground_truth")
    odom = read_topic(sequence_bag, "/odom")
    g0 = gt.at(np.array([odom.t[0]]))
    # anchor = g0 ⊕ odom0^-1
    c, s = math.cos(odom.yaw[0]), math.sin(odom.yaw[0])
    inv = Traj2D(np.array([odom.t[0]]), np.array([-(c * odom.x[0] + s * odom.y[0])]),
                 np.array([-(-s * odom.x[0] + c * odom.y[0])]), np.array([-odom.yaw[0]]))
    anchor = compose(g0, inv)
    n = len(odom)
    rep = Traj2D(odom.t, np.full(n, anchor.x[0]), np.full(n, anchor.y[0]), np.full(n, anchor.yaw[0]))
    return compose(rep, odom)
