"""The robot-run simulator (ogm2pgbm's simulate_run) through its command line, read back from the bag."""
from __future__ import annotations

import math
import os
import subprocess

import numpy as np
import pytest
from raycast_oracle import cast_scan
from rosbags.rosbag1 import Reader
from scenario_bench.grid import FREE, OCCUPIED, GridMap, save_map
from scenario_bench.people import PeopleConfig, walk_people
from scenario_bench.scenario import stream_rng
from scenario_bench.simulate import SimOptions, simulate_run
from scenario_bench.trajectories import typestore_for

T0 = 1.7e9  # simulate_run's default sim time of t = 0


def simulate_run_t(*args, **kw):
    """simulate_run with a timeout fit for the tests' short runs (a hang is a failure, not a stuck suite)."""
    return simulate_run(*args, timeout=60.0, **kw)


def _yaw(q):
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


def read_bag(path):
    out = {"scan": [], "gt": {}, "odom": [], "tf": [], "tf_static": [], "types": {}}
    with Reader(path) as r:
        store = typestore_for(r)
        for c in r.connections:
            out["types"][c.topic] = c.msgtype
        for conn, _, raw in r.messages():
            msg = store.deserialize_ros1(raw, conn.msgtype)
            stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9 if hasattr(msg, "header") else None
            if conn.topic == "/scan":
                out["scan"].append((msg.header.stamp.sec, msg.header.stamp.nanosec, msg))
            elif conn.topic == "/ground_truth":
                out["gt"][(msg.header.stamp.sec, msg.header.stamp.nanosec)] = msg
            elif conn.topic == "/odom":
                out["odom"].append((stamp, msg))
            elif conn.topic == "/tf":
                out["tf"].append(msg)
            elif conn.topic == "/tf_static":
                out["tf_static"].append(msg)
    return out


def _slice_route(route, t0, t1, path):
    m = (route.t >= t0) & (route.t <= t1)
    with open(path, "w") as f:
        f.write("t,x,y,yaw\n")
        for t, x, y, a in zip(route.t[m] - t0, route.x[m], route.y[m], route.yaw[m]):
            f.write("%.4f,%.6f,%.6f,%.6f\n" % (t, x, y, a))


@pytest.fixture(scope="module")
def s2_run(scen, tmp_path_factory):
    """10 s of the route through S2 with walking people, noise-free."""
    d = tmp_path_factory.mktemp("sim")
    world = scen.worlds["S2"]
    yaml_path = save_map(world.grid, str(d / "S2"))
    traj = str(d / "traj.csv")
    _slice_route(scen.route, 20.0, 30.0, traj)
    people = walk_people(world.blocked, world.grid, scen.rooms, scen.route, PeopleConfig(count=4),
                         stream_rng(1, "people-test"))
    m = (people["t"] >= 20.0) & (people["t"] <= 30.0)
    tracks = {k: v[m] for k, v in people.items()}
    tracks["t"] = tracks["t"] - 20.0
    people_csv = str(d / "people.csv")
    with open(people_csv, "w") as f:
        f.write("t,id,x,y,radius\n")
        for i in np.lexsort((tracks["t"], tracks["id"])):
            f.write("%.4f,%d,%.6f,%.6f,%.3f\n" % (tracks["t"][i], tracks["id"][i], tracks["x"][i], tracks["y"][i],
                                                   tracks["radius"][i]))
    # The oracle reads the people as the simulator does, from the file (6 decimals): a beam that grazes a person
    # magnifies a 1e-7 m difference in the disc's centre into 1e-4 m of range.
    data = np.genfromtxt(people_csv, delimiter=",", names=True)
    tracks = {k: np.asarray(data[k]) for k in ("t", "id", "x", "y", "radius")}
    bag = str(d / "run.bag")
    summary = simulate_run_t(yaml_path, traj, bag, SimOptions(noise_free=True, sensor="ideal"), people_csv)
    return {"world": world.grid, "bag": bag, "summary": summary, "people": tracks, "traj": traj, "yaml": yaml_path,
            "dir": d}


def _people_at(tracks, t):
    discs = []
    for pid in np.unique(tracks["id"]):
        m = tracks["id"] == pid
        ts = tracks["t"][m]
        if t < ts[0] or t > ts[-1]:
            continue
        discs.append((float(np.interp(t, ts, tracks["x"][m])), float(np.interp(t, ts, tracks["y"][m])),
                      float(tracks["radius"][m][0])))
    return discs


def test_noise_free_scans_match_ray_casting_in_the_world_from_the_ground_truth(s2_run):
    bag = read_bag(s2_run["bag"])
    (static,) = bag["tf_static"]
    (laser,) = static.transforms
    assert (laser.header.frame_id, laser.child_frame_id) == ("base_link", "laser")
    lx, ly, lyaw = laser.transform.translation.x, laser.transform.translation.y, _yaw(laser.transform.rotation)
    fov = 270.0 * math.pi / 180.0
    angles = -fov / 2 + np.arange(1081) * (fov / 1080)
    compared = mismatched = occluded_by_people = 0
    for sec, nsec, scan in bag["scan"]:
        gt = bag["gt"][(sec, nsec)]  # the truth is stamped at every scan
        g = gt.pose
        yaw = _yaw(g.orientation)
        x = g.position.x + lx * math.cos(yaw) - ly * math.sin(yaw)
        y = g.position.y + lx * math.sin(yaw) + ly * math.cos(yaw)
        t = (sec - T0) + nsec * 1e-9
        discs = _people_at(s2_run["people"], t)
        expected = cast_scan(s2_run["world"], x, y, yaw + lyaw, angles, 0.06, 10.0, discs)
        walls_only = cast_scan(s2_run["world"], x, y, yaw + lyaw, angles, 0.06, 10.0)
        got = np.asarray(scan.ranges, float)
        both_inf = np.isinf(expected) & np.isinf(got)
        with np.errstate(invalid="ignore"):
            close = np.abs(expected.astype(np.float32) - got) <= 2e-5
        mismatched += int(np.sum(~(both_inf | close)))
        compared += len(got)
        occluded_by_people += int(np.sum(expected < walls_only - 1e-6))
    assert len(bag["scan"]) == 400
    assert compared == 400 * 1081
    assert mismatched == 0, f"{mismatched} of {compared} beams differ"
    assert occluded_by_people > 200  # the people were seen


def test_the_bag_holds_the_sensor_streams_on_their_schedules(s2_run):
    bag = read_bag(s2_run["bag"])
    assert bag["types"] == {"/scan": "sensor_msgs/msg/LaserScan", "/odom": "nav_msgs/msg/Odometry",
                            "/tf": "tf2_msgs/msg/TFMessage", "/tf_static": "tf2_msgs/msg/TFMessage",
                            "/ground_truth": "geometry_msgs/msg/PoseStamped"}
    scans = bag["scan"]
    st = np.array([s + n * 1e-9 for s, n, _ in scans]) - T0
    assert np.allclose(st, 0.005 + 0.025 * np.arange(len(st)), atol=1e-6)  # 40 Hz, own phase
    ot = np.array([t for t, _ in bag["odom"]]) - T0
    assert np.allclose(ot, 0.02 * np.arange(len(ot)), atol=1e-6)  # 50 Hz
    msg = scans[0][2]
    assert msg.header.frame_id == "laser" and len(msg.ranges) == 1081
    assert msg.angle_min == pytest.approx(-0.75 * math.pi, abs=1e-6)
    assert msg.angle_increment == pytest.approx(math.radians(0.25), abs=1e-7)
    assert (msg.range_min, msg.range_max) == (pytest.approx(0.06), pytest.approx(10.0))
    assert msg.time_increment == 0.0  # cast at once, like Gazebo's laser
    assert any(math.isinf(r) for s in scans for r in s[2].ranges)  # no return = +Inf
    o = bag["odom"][0][1]
    assert (o.header.frame_id, o.child_frame_id) == ("odom", "base_link")
    assert (o.pose.pose.position.x, o.pose.pose.position.y) == (0.0, 0.0)  # odometry starts at zero
    tf = bag["tf"][0].transforms[0]
    assert (tf.header.frame_id, tf.child_frame_id) == ("odom", "base_link")
    assert len(bag["gt"]) == len(set(np.round(np.concatenate([st, ot]), 6).tolist()))  # truth at every tick
    laser = bag["tf_static"][0].transforms[0]
    assert laser.transform.translation.x == pytest.approx(0.2)
    assert s2_run["summary"]["speed"] > 5  # far faster than real time


def _box_world(path):
    """A 16 m x 6 m empty hall (walls one cell thick)."""
    cells = np.full((120, 320), FREE, np.int8)
    cells[0, :] = cells[-1, :] = cells[:, 0] = cells[:, -1] = OCCUPIED
    return save_map(GridMap(cells, 0.05, (-1.0, -3.0)), path)


def _straight(path, speed=1.1, duration=10.0):
    with open(path, "w") as f:
        f.write("t,x,y,yaw\n")
        for t in np.arange(0.0, duration + 1e-9, 0.01):
            f.write(f"{t:.4f},{speed * t:.6f},0.0,0.0\n")


def _end_pose(bag_path):
    odom = read_bag(bag_path)["odom"]
    p = odom[-1][1].pose.pose
    return p.position.x, p.position.y, _yaw(p.orientation)


def test_odometry_drift_through_the_tool_matches_the_configured_noise(tmp_path):
    world = _box_world(str(tmp_path / "hall"))
    traj = str(tmp_path / "line.csv")
    _straight(traj)  # 11 m at 1.1 m/s: 50 increments of 0.22 m
    alpha2, alpha3 = 0.0006, 0.02
    ends = []
    for seed in range(1, 41):
        opt = SimOptions(seed=seed, odom_alpha=(0.0, alpha2, alpha3, 0.0), sensor="ideal")
        simulate_run_t(world, traj, str(tmp_path / "run.bag"), opt)
        ends.append(_end_pose(str(tmp_path / "run.bag")))
    ends = np.array(ends)
    n, L = 50, 0.22
    along = np.std(ends[:, 0] - 11.0, ddof=1)
    heading = np.std(ends[:, 2], ddof=1)
    # 40 samples estimate a standard deviation within about 11 % (1 sigma): 35 % is 3 sigma.
    assert along == pytest.approx(math.sqrt(n * alpha3) * L, rel=0.35)
    assert heading == pytest.approx(math.sqrt(2 * n * alpha2) * L, rel=0.35)
    exact = SimOptions(noise_free=True, sensor="ideal")
    simulate_run_t(world, traj, str(tmp_path / "exact.bag"), exact)
    x, y, a = _end_pose(str(tmp_path / "exact.bag"))
    assert (x, y, a) == (pytest.approx(11.0, abs=1e-6), pytest.approx(0.0, abs=1e-9), pytest.approx(0.0, abs=1e-9))


def test_range_noise_has_the_configured_spread(s2_run, tmp_path):
    noisy = str(tmp_path / "noisy.bag")
    simulate_run_t(s2_run["yaml"], s2_run["traj"], noisy, SimOptions(range_noise=0.02, seed=5, sensor="ideal"))
    a = np.array([s[2].ranges for s in read_bag(s2_run["bag"])["scan"]], float)
    b = np.array([s[2].ranges for s in read_bag(noisy)["scan"]], float)
    # The noisy run has no people: where none stood both see the same walls; beams that differ by more than
    # 10 cm (5 sigma) are the ones a person blocked in the first run.
    both = np.isfinite(a) & np.isfinite(b)
    d = b[both] - a[both]
    d = d[np.abs(d) < 0.1]
    assert np.std(d) == pytest.approx(0.02, rel=0.05)
    assert abs(np.mean(d)) < 0.002


def test_kidnapping_moves_the_truth_but_not_the_odometry(tmp_path):
    world = _box_world(str(tmp_path / "hall"))
    traj = str(tmp_path / "line.csv")
    _straight(traj, speed=1.0, duration=12.0)
    bag = str(tmp_path / "kidnap.bag")
    summary = simulate_run_t(world, traj, bag, SimOptions(noise_free=True, kidnap_at=4.0, kidnap_skip=6.0, sensor="ideal"))
    assert summary["duration_s"] == pytest.approx(6.0)
    data = read_bag(bag)
    gt = sorted(((k[0] - T0) + k[1] * 1e-9, v.pose.position.x) for k, v in data["gt"].items())
    jumps = [(t1, x1 - x0) for (t0, x0), (t1, x1) in zip(gt, gt[1:]) if x1 - x0 > 0.5]
    assert len(jumps) == 1 and jumps[0][0] == pytest.approx(4.0, abs=0.03) and jumps[0][1] == pytest.approx(6.0, abs=0.05)
    ox = [m.pose.pose.position.x for _, m in data["odom"]]
    assert max(np.diff(ox)) < 0.03  # the wheels did not jump
    assert ox[-1] == pytest.approx(6.0, abs=1e-6)


def test_bad_inputs_get_one_clear_error(workspace, tmp_path):
    tool = workspace["simulate_run"]
    world = _box_world(str(tmp_path / "hall"))
    traj = str(tmp_path / "line.csv")
    _straight(traj, speed=2.0, duration=10.0)  # runs into the wall at x = 15

    def run(*args):
        return subprocess.run([tool, *args], capture_output=True, text=True, timeout=60)
    r = run("--world", str(tmp_path / "missing.yaml"), "--trajectory", traj, "--out", str(tmp_path / "x.bag"))
    assert r.returncode == 2 and "missing.yaml" in r.stderr
    r = run("--world", world, "--trajectory", traj, "--out", str(tmp_path / "x.bag"))
    assert r.returncode == 2 and "not drivable" in r.stderr and "line.csv" in r.stderr
    assert not os.path.exists(tmp_path / "x.bag")
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,y,yaw\n0,0,0,0\n0.1,abc,0,0\n")
    r = run("--world", world, "--trajectory", str(bad), "--out", str(tmp_path / "x.bag"))
    assert r.returncode == 2 and "bad.csv:3" in r.stderr and "'x'" in r.stderr
