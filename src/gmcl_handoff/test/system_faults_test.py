#!/usr/bin/python3
"""Fault injection into the whole system (launch/localization.launch) during one run, on this rostest's master.

A bench run (S1-2 by default: the BIM world with walking people) with a kidnapping is made by the bench; the test
cuts two faults into a copy of its bag and injects two more live while the bag plays (sim time):

  scan stream stops      /scan messages of [scan_gap_at, +5 s) left out of the bag, then the scans resume
  odometry tf missing    /tf odom -> base_link of [tf_gap_at, +2 s) left out (the /odom topic stays)
  kidnapping             bench/run --kidnap-at: the robot is moved ahead along its route (>= 3 m), odometry
                         does not see it
  map server restarted   the MapServerNodelet unloaded, and loaded again a second later, through the nodelet
                         manager's services (unload_nodelet, load_nodelet)
  graph localizer        the same for the GraphLocalizerNodelet
  restarted

After each fault the system must recover by itself before the next one, within the fault's bound: the pose it
puts out (tf map -> odom composed with odometry, at the scans' times) back within max_error of /ground_truth and
staying there (every map -> odom message for hold seconds, none of them over 0.5 s apart: a localizer is
publishing), and the nominal state back (the graph localizer tracking and publishing map -> odom, GMCL dormant).
Over the whole run: never both localizers publishing map -> odom, no repeated or backward map -> odom stamps, no
silence over 1 s outside the faults and their recoveries, the manager and its three nodelets running at the end.
The measured times to recover are printed.
"""
import bisect
import math
import os
import subprocess
import sys
import tempfile
import threading
import time
import unittest

import rosbag
import rosgraph
import rospy
import rostest
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from graph_localizer.msg import LocalizationStatus
from nav_msgs.msg import OccupancyGrid, Odometry
from nodelet.srv import NodeletLoad, NodeletUnload
from rosgraph_msgs.msg import Clock
from tf2_msgs.msg import TFMessage

import system_common as sc

PKG = "gmcl_handoff"
TYPES = {"/map_server": "bim_map_server/MapServerNodelet", "/graph_localizer": "graph_localizer/GraphLocalizerNodelet"}
# The remappings of localization.launch's nodelets (as resolved names, as the nodelet loader passes them).
REMAPS = {"/map_server": [], "/graph_localizer": [("/scan", "/scan")]}


class Recorder:
    """What the checks need, as it arrives; sim time from /clock."""

    def __init__(self):
        self.lock = threading.Lock()
        self.clock = 0.0
        self.map_odom = []           # (stamp [ns], x, y, yaw)
        self.odom = sc.Trajectory()  # /odom: stays when the tf is cut
        self.truth = sc.Trajectory()
        self.status = {"gmcl": [], "graph_localizer": []}  # (stamp [s], state, publishing_tf, message)
        self.flags = []              # (who, publishing_tf or None = gone) in receipt order
        self.maps = []               # sim time of every /map received
        self.graph_poses = {}        # stamp [ns] -> (x, y) of graph_pose (diagnostics: errors.csv)
        rospy.Subscriber("/clock", Clock, self.on_clock, queue_size=1)
        rospy.Subscriber("/tf", TFMessage, self.on_tf, queue_size=2000)
        rospy.Subscriber("/odom", Odometry, self.on_odom, queue_size=2000)
        rospy.Subscriber("/ground_truth", PoseStamped, self.on_truth, queue_size=2000)
        rospy.Subscriber("/map", OccupancyGrid, self.on_map, queue_size=2)
        rospy.Subscriber("/graph_pose", PoseWithCovarianceStamped, self.on_graph_pose, queue_size=500)
        for who, topic in (("gmcl", "/gmcl/status"), ("graph_localizer", "/graph_localizer/status")):
            rospy.Subscriber(topic, LocalizationStatus, self.on_status(who), queue_size=100)

    def on_clock(self, msg):
        self.clock = msg.clock.to_sec()

    def on_tf(self, msg):
        for t in msg.transforms:
            if t.header.frame_id.lstrip("/") == "map" and t.child_frame_id.lstrip("/") == "odom":
                with self.lock:
                    self.map_odom.append((t.header.stamp.to_nsec(), t.transform.translation.x,
                                          t.transform.translation.y, sc.yaw_of(t.transform.rotation)))

    def on_odom(self, msg):
        p = msg.pose.pose
        with self.lock:
            self.odom.add(msg.header.stamp.to_nsec(), p.position.x, p.position.y, sc.yaw_of(p.orientation))

    def on_truth(self, msg):
        p = msg.pose
        with self.lock:
            self.truth.add(msg.header.stamp.to_nsec(), p.position.x, p.position.y, sc.yaw_of(p.orientation))

    def on_graph_pose(self, msg):
        self.graph_poses[msg.header.stamp.to_nsec()] = (msg.pose.pose.position.x, msg.pose.pose.position.y)

    def on_map(self, msg):
        self.maps.append(self.clock)

    def on_status(self, who):
        def callback(msg):
            with self.lock:
                self.status[who].append((msg.header.stamp.to_sec(), msg.state, msg.publishing_tf, msg.message))
                self.flags.append((who, msg.publishing_tf))
        return callback

    def gone(self, who):
        """The nodelet `who` was unloaded: its last (latched) status no longer holds."""
        with self.lock:
            self.flags.append((who, None))


def cut_faults(src, dst, scan_gap, tf_gap):
    """Copies the bag without the /scan messages stamped in scan_gap and the odom -> base_link transforms stamped
    in tf_gap (both (start, end) in s); returns the counts left out."""
    dropped_scans = dropped_tf = 0
    with rosbag.Bag(src) as bag, rosbag.Bag(dst, "w") as out:
        for topic, raw, t, conn in bag.read_messages(raw=True, return_connection_header=True):
            if topic in ("/scan", "/tf"):
                msg = raw[4]()
                msg.deserialize(raw[1])
                if topic == "/scan":
                    if scan_gap[0] <= msg.header.stamp.to_sec() < scan_gap[1]:
                        dropped_scans += 1
                        continue
                else:
                    keep = [x for x in msg.transforms
                            if not (x.header.frame_id.lstrip("/") == "odom" and x.child_frame_id.lstrip("/") == "base_link"
                                    and tf_gap[0] <= x.header.stamp.to_sec() < tf_gap[1])]
                    if len(keep) != len(msg.transforms):
                        dropped_tf += len(msg.transforms) - len(keep)
                        if not keep:
                            continue
                        msg.transforms = keep
                        out.write(topic, msg, t, connection_header=conn)
                        continue
            out.write(topic, raw, t, raw=True, connection_header=conn)
    return dropped_scans, dropped_tf


class Fault:
    def __init__(self, name, start, end, bound, nodelet=None):
        self.name, self.start, self.end, self.bound, self.nodelet = name, start, end, bound, nodelet
        self.pose_s = None     # seconds after `end` until the pose error is back (whoever publishes map -> odom)
        self.nominal_s = None  # ... and the graph localizer tracks again, GMCL dormant: recovered
        self.max_error = None                # during the fault and its recovery [m]
        self.note = ""

    @property
    def recovered_s(self):
        return self.nominal_s


class FaultsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("system_faults_test")
        cls.work, cls.launch, cls.play = None, None, None
        try:
            cls.run_system()
        except BaseException:
            sc.stop_group(cls.play)
            sc.stop_group(cls.launch)
            sc.remove_work(cls.work, "faults test")
            raise

    @classmethod
    def tearDownClass(cls):
        sc.remove_work(cls.work, "faults test")

    @classmethod
    def run_system(cls):
        g = rospy.get_param
        workspace = g("~workspace")
        cls.max_error, cls.hold = g("~max_error", 0.1), g("~hold", 2.0)
        cls.work = tempfile.mkdtemp(prefix="system_faults_")
        map_yaml, pbstream, bench_bag = sc.bench_run(workspace, g("~ifc"), g("~scenario", "S1-2"), g("~duration", 110.0),
                                                     cls.work, seed=g("~seed", 1), kidnap_at=g("~kidnap_at", 40.0))
        with rosbag.Bag(bench_bag) as b:
            t0, cls.t_end = b.get_start_time(), b.get_end_time()
        cls.t0 = t0
        scan_gap = (t0 + g("~scan_gap_at", 10.0), t0 + g("~scan_gap_at", 10.0) + 5.0)
        tf_gap = (t0 + g("~tf_gap_at", 25.0), t0 + g("~tf_gap_at", 25.0) + 2.0)
        kidnap = t0 + g("~kidnap_at", 40.0)
        # Bounds [s] after the fault's end, with their reasons in system_faults.test.in.
        cls.faults = [Fault("scan stream stops 5 s", scan_gap[0], scan_gap[1], g("~bound_scan_gap", 3.0)),
                      Fault("odom -> base_link tf missing 2 s", tf_gap[0], tf_gap[1], g("~bound_tf_gap", 1.0)),
                      # lost_timeout 2 s, GMCL's global localization until one place is left (its hand-off waits
                      # until the scans told the places apart: 3-5 s) and the hand-off.
                      Fault("kidnapping", kidnap, kidnap, g("~bound_kidnap", 12.0)),
                      Fault("map server restarted", t0 + g("~map_server_at", 60.0), None, g("~bound_map_server", 1.0),
                            "/map_server"),
                      Fault("graph localizer restarted", t0 + g("~graph_localizer_at", 80.0), None,
                            g("~bound_graph_localizer", 8.0), "/graph_localizer")]
        bag = os.path.join(cls.work, "faults.bag")
        cls.dropped = cut_faults(bench_bag, bag, scan_gap, tf_gap)
        print("[faults test] %s: %d scans and %d odom -> base_link transforms left out" % ((bag,) + cls.dropped),
              file=sys.stderr)

        cls.rec = Recorder()
        cls.launch = sc.start_localization(workspace, map_yaml, pbstream, os.path.join(cls.work, "localization.log"),
                                           seed=g("~gmcl_seed", 1))
        master = rosgraph.Master("/system_faults_test")
        deadline = time.time() + 60.0
        while time.time() < deadline and not sc.scan_subscribed(master):
            time.sleep(0.2)
        cls.startup_ok = sc.scan_subscribed(master)
        while time.time() < deadline and not any(s[3] != "waiting for a map" for s in cls.rec.status["gmcl"]):
            time.sleep(0.2)
        cls.play = subprocess.Popen(["rosbag", "play", "--clock", "-q", "-d", "1", "-r", str(g("~rate", 1.0)), bag],
                                    stdout=subprocess.DEVNULL, start_new_session=True)
        cls.live_errors = []
        for f in cls.faults:
            if f.nodelet:
                cls.restart(f, g("~down", 1.0))
        cls.play_code = cls.play.wait()
        time.sleep(2.0)
        cls.nodelets = sc.loaded_nodelets()
        cls.manager_alive = sc.node_alive(master, sc.MANAGER, "/system_faults_test")
        cls.launch_running = cls.launch.poll() is None
        sc.stop_group(cls.launch)
        cls.analyse()

    @classmethod
    def restart(cls, fault, down):
        """Unloads the fault's nodelet when the sim clock reaches fault.start, loads it again `down` s (wall) later
        with its parameters (still on the parameter server) and remappings."""
        while cls.rec.clock < fault.start and cls.play.poll() is None:
            time.sleep(0.01)
        if cls.play.poll() is not None:
            cls.live_errors.append("%s: the bag ended before the fault" % fault.name)
            return
        manager = sc.MANAGER
        fault.start = cls.rec.clock
        try:
            res = rospy.ServiceProxy(manager + "/unload_nodelet", NodeletUnload)(name=fault.nodelet)
            cls.rec.gone(fault.nodelet.lstrip("/"))
            if not res.success:
                cls.live_errors.append("%s: unload_nodelet %s failed" % (fault.name, fault.nodelet))
            time.sleep(down)
            remaps = REMAPS[fault.nodelet]
            res = rospy.ServiceProxy(manager + "/load_nodelet", NodeletLoad)(
                name=fault.nodelet, type=TYPES[fault.nodelet], remap_source_args=[a for a, _ in remaps],
                remap_target_args=[b for _, b in remaps], my_argv=[], bond_id="")
            if not res.success:
                cls.live_errors.append("%s: load_nodelet %s failed" % (fault.name, fault.nodelet))
        except rospy.ServiceException as e:
            cls.live_errors.append("%s: %s" % (fault.name, e))
        fault.end = cls.rec.clock
        print("[faults test] %s: unloaded at t=%.2f, loaded again at t=%.2f" % (
            fault.nodelet, fault.start - cls.t0, fault.end - cls.t0), file=sys.stderr)

    # --- Analysis ---
    @classmethod
    def analyse(cls):
        rec = cls.rec
        cls.errors = []  # (scan time [s], error [m]) of every map -> odom message
        for m in rec.map_odom:
            e = sc.system_error(m, rec.odom, rec.truth)
            cls.errors.append((m[0] * 1e-9 - sc.TRANSFORM_TOLERANCE, None if e is None else e[1]))
        for i, f in enumerate(cls.faults):
            if f.end is None:
                continue
            limit = cls.faults[i + 1].start if i + 1 < len(cls.faults) else cls.t_end
            f.pose_s = cls.recovery(f, limit)
            f.nominal_s = cls.recovery(f, limit, cls.nominal_timeline(f))
            during = [e for t, e in cls.errors if f.start <= t <= limit and e is not None
                      and (f.recovered_s is None or t <= f.end + f.recovered_s)]
            f.max_error = max(during) if during else None
            if f.nodelet == "/map_server":
                after = [t for t in rec.maps if t >= f.end]
                f.note = "/map served again %.2f s after the load" % (after[0] - f.end) if after else "/map not served again"
                f.map_again_s = after[0] - f.end if after else None
        if os.environ.get("SYSTEM_TEST_KEEP"):
            # The system's error and the graph localizer's own (graph_pose, before the map -> odom smoothing).
            with open(os.path.join(cls.work, "errors.csv"), "w") as f:
                f.write("t,error,graph_pose_error\n")
                for (t, e), m in zip(cls.errors, rec.map_odom):
                    scan = m[0] - int(sc.TRANSFORM_TOLERANCE * 1e9)
                    g, truth = rec.graph_poses.get(scan), rec.truth.at(scan, 0.03e9)
                    ge = "" if g is None or truth is None else "%.4f" % math.hypot(g[0] - truth[0], g[1] - truth[1])
                    f.write("%.3f,%s,%s\n" % (t - cls.t0, "" if e is None else "%.4f" % e, ge))
            with open(os.path.join(cls.work, "statuses.csv"), "w") as f:
                f.write("t,who,state,publishing_tf,message\n")
                for who, store in rec.status.items():
                    for stamp, state, flag, message in store:
                        f.write("%.3f,%s,%d,%d,%s\n" % (stamp - cls.t0, who, state, flag, message.replace(",", ";")))
        cls.print_report()

    @classmethod
    def nominal_timeline(cls, fault):
        """[(stamp [s], nominal)] at every status change: nominal = the graph localizer tracking and publishing
        map -> odom, GMCL dormant (a restarted localizer's status from before its restart does not count)."""
        events = []
        for who, store in cls.rec.status.items():
            for stamp, state, flag, _ in store:
                if fault.nodelet and fault.nodelet.lstrip("/") == who and stamp < fault.end:
                    continue
                events.append((stamp, who, state, flag))
        events.sort()
        latest, out = {}, []
        for stamp, who, state, flag in events:
            latest[who] = (state, flag)
            out.append((stamp, latest.get("graph_localizer") == (LocalizationStatus.TRACKING, True)
                        and latest.get("gmcl", (None,))[0] == LocalizationStatus.DORMANT))
        return out

    @classmethod
    def recovery(cls, fault, limit, nominal=None):
        """Seconds after the fault's end until the first map -> odom message from which on, for `hold` s, every
        one is within max_error and none is over 0.5 s after the previous one (a localizer publishes); with
        `nominal` (a nominal_timeline), the state is nominal all that time too. None: not before `limit`."""
        def nominal_at(t):
            i = bisect.bisect_right(nominal, (t, True)) - 1
            return i >= 0 and nominal[i][1]
        es = [(t, e) for t, e in cls.errors if t >= fault.end]
        for i, (t, e) in enumerate(es):
            if t > limit - cls.hold:
                return None
            ok, prev = True, t
            for t2, e2 in es[i:]:
                if t2 > t + cls.hold:
                    break
                if e2 is None or e2 > cls.max_error or t2 - prev > 0.5 or (nominal is not None and not nominal_at(t2)):
                    ok = False
                    break
                prev = t2
            if ok and prev >= t + cls.hold - 0.5:
                return t - fault.end
        return None

    @classmethod
    def print_report(cls):
        print("\nfault injection (sim time from the bag's start; recovery = seconds after the fault's end until the "
              "pose error stays below %.2f m and the graph localizer tracks again, GMCL dormant):" % cls.max_error)
        print("  %-34s %15s %9s %13s %11s %9s %s" % ("fault", "window [s]", "pose [s]", "recovered [s]",
                                                     "max err [m]", "bound [s]", ""))
        for f in cls.faults:
            fmt = lambda v: "-" if v is None else "%.2f" % v
            print("  %-34s %7s-%7s %9s %13s %11s %9.1f %s" % (
                f.name, fmt(f.start - cls.t0), fmt(None if f.end is None else f.end - cls.t0), fmt(f.pose_s),
                fmt(f.nominal_s), fmt(f.max_error), f.bound, f.note))
        print()

    # --- Tests ---
    def test_0_run_happened(self):
        self.assertTrue(self.startup_ok, "nothing in the nodelet manager subscribed to /scan within 60 s")
        self.assertEqual(self.play_code, 0)
        self.assertEqual(self.live_errors, [])
        self.assertGreater(self.dropped[0], 150, "scans left out: %d (5 s at 40 Hz)" % self.dropped[0])
        self.assertGreater(self.dropped[1], 80, "odom -> base_link transforms left out: %d (2 s at 50 Hz)" % self.dropped[1])

    def test_recovers_from_every_fault_within_its_bound(self):
        problems = []
        for f in self.faults:
            if f.recovered_s is None:
                problems.append("%s: not recovered before the next fault (pose %s, state %s)" % (
                    f.name, f.pose_s, f.nominal_s))
            elif f.recovered_s > f.bound:
                problems.append("%s: recovered after %.2f s, bound %.1f s" % (f.name, f.recovered_s, f.bound))
        self.assertEqual(problems, [])

    def test_map_served_again_after_its_restart(self):
        f = next(f for f in self.faults if f.nodelet == "/map_server")
        self.assertIsNotNone(f.map_again_s, "no /map after the map server was loaded again")
        self.assertLess(f.map_again_s, f.bound)

    def test_exactly_one_map_to_odom_publisher(self):
        latest, both = {}, 0
        for who, flag in self.rec.flags:
            latest[who] = flag
            both += all(latest.get(w) for w in ("gmcl", "graph_localizer"))
        self.assertEqual(both, 0, "status messages with both localizers publishing map -> odom: %d" % both)
        stamps = [m[0] for m in self.rec.map_odom]
        self.assertGreater(len(stamps), 1000)
        repeated = len(stamps) - len(set(stamps))
        backwards = sum(1 for a, b in zip(stamps, stamps[1:]) if b < a)
        self.assertEqual((repeated, backwards), (0, 0), "map -> odom: repeated stamps, stamps going back")
        # No silence over 1 s except during a fault and its recovery.
        excused = [(f.start, f.end + (f.recovered_s or 0.0) + 0.5) for f in self.faults if f.end is not None]
        gaps = [(a * 1e-9, b * 1e-9) for a, b in zip(stamps, stamps[1:]) if (b - a) * 1e-9 > 1.0]
        bad = [(a - self.t0, b - self.t0) for a, b in gaps
               if not any(s - 0.5 <= a - sc.TRANSFORM_TOLERANCE and b - sc.TRANSFORM_TOLERANCE <= e for s, e in excused)]
        self.assertEqual(bad, [], "map -> odom silent outside the faults (from, to)")

    def test_nominal_and_everything_running_at_the_end(self):
        self.assertTrue(self.launch_running, "roslaunch localization.launch exited during the run")
        self.assertTrue(self.manager_alive, "the nodelet manager does not answer")
        self.assertEqual(self.nodelets, sorted(sc.NODELETS))
        # The statuses since the last restart: the graph localizer tracking and publishing, GMCL dormant.
        timeline = self.nominal_timeline(self.faults[-1])
        self.assertTrue(timeline and timeline[-1][1], "not nominal at the end: graph localizer %s, GMCL %s" % (
            self.rec.status["graph_localizer"][-1][1:], self.rec.status["gmcl"][-1][1:]))
        final = [e for _, e in self.errors[-40:] if e is not None]
        self.assertTrue(final)
        self.assertLess(max(final), self.max_error)


if __name__ == "__main__":
    rostest.rosrun(PKG, "system_faults", FaultsTest, sys.argv)
