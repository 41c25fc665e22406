#!/usr/bin/python3
"""GMCL on a simulated bench run, with the hand-off to a (fake) graph localizer and a kidnapping.

Makes the bag (the scenario bench's bench/run with --kidnap-at, or gmcl_handoff's make_scenario_bag), plays it with --clock, records /tf, gmcl_pose, handoff/pose, both
status topics and the ground truth, then checks: global localization converges within 0.5 m, the hand-off
is accepted once (per lost episode; a wrong one in a look-alike spot is rejected by the graph localizer and
reported) with no map -> odom jump at the switch, exactly one node publishes map -> odom at any time, and
after the kidnapping GMCL wakes up, relocalizes and hands off again.
"""
import bisect
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from graph_localizer.msg import LocalizationStatus
from tf2_msgs.msg import TFMessage

PKG = "gmcl_handoff"


def yaw_of(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def angle_diff(a, b):
    return math.atan2(math.sin(a - b), math.cos(a - b))


class Recorder:
    def __init__(self):
        self.map_odom = []     # (receipt order, callerid, stamp, x, y, yaw)
        self.gmcl_poses = []   # (stamp, x, y, yaw)
        self.handoffs = []
        self.truth = {}        # stamp (ns) -> (x, y, yaw)
        self.gmcl_status = []
        self.graph_status = []
        rospy.Subscriber("/tf", TFMessage, self.on_tf, queue_size=1000)
        rospy.Subscriber("gmcl_pose", PoseWithCovarianceStamped, self.on_pose(self.gmcl_poses), queue_size=100)
        rospy.Subscriber("handoff/pose", PoseWithCovarianceStamped, self.on_pose(self.handoffs), queue_size=10)
        rospy.Subscriber("ground_truth", PoseStamped, self.on_truth, queue_size=1000)
        rospy.Subscriber("gmcl/status", LocalizationStatus, lambda m: self.gmcl_status.append(m), queue_size=100)
        rospy.Subscriber("graph_localizer/status", LocalizationStatus, lambda m: self.graph_status.append(m),
                         queue_size=100)

    def on_tf(self, msg):
        caller = msg._connection_header.get("callerid", "?")
        for t in msg.transforms:
            if t.header.frame_id.lstrip("/") == "map" and t.child_frame_id.lstrip("/") == "odom":
                r = t.transform.rotation
                self.map_odom.append((caller, t.header.stamp.to_sec(), t.transform.translation.x,
                                      t.transform.translation.y, yaw_of(r)))

    @staticmethod
    def on_pose(store):
        def callback(msg):
            p = msg.pose.pose
            store.append((msg.header.stamp.to_sec(), p.position.x, p.position.y, yaw_of(p.orientation),
                          msg.pose.covariance))
        return callback

    def on_truth(self, msg):
        self.truth[msg.header.stamp.to_nsec()] = (msg.pose.position.x, msg.pose.position.y, yaw_of(msg.pose.orientation))

    def truth_at(self, stamp):
        """The ground truth recorded at `stamp` [s] (within 1 ms: a float of epoch seconds has no ns)."""
        if len(getattr(self, "_keys", ())) != len(self.truth):
            self._keys = sorted(self.truth)
        ns = int(round(stamp * 1e9))
        i = bisect.bisect_left(self._keys, ns)
        best = min((k for k in self._keys[max(0, i - 1):i + 1]), key=lambda k: abs(k - ns), default=None)
        return self.truth[best] if best is not None and abs(best - ns) <= 1000000 else None

    def error(self, pose):
        t = self.truth_at(pose[0])
        return None if t is None else math.hypot(pose[1] - t[0], pose[2] - t[1])


class ScenarioTest(unittest.TestCase):
    rec = None

    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_scenario")
        cls.start = rospy.get_param("~start_time", 100.0)
        cls.kidnap = rospy.get_param("~kidnap_time", 25.0)
        cls.duration = rospy.get_param("~duration", 45.0)
        cls.rec = Recorder()
        out = tempfile.mkdtemp(prefix="gmcl_scenario_")
        cls.work = out
        if rospy.has_param("~bench_scenario"):
            # A bench run (bench/run: the IFC's as-designed map, the scenario's as-built world) with the robot
            # moved ahead along its route at kidnap_time (odometry does not notice).
            from system_common import bench_run
            _, _, bag = bench_run(rospy.get_param("~workspace"), rospy.get_param("~ifc"),
                                  rospy.get_param("~bench_scenario"), cls.duration, out,
                                  seed=rospy.get_param("~seed", 1), kidnap_at=cls.kidnap)
            import rosbag
            with rosbag.Bag(bag) as b:
                cls.start = b.get_start_time()
        else:
            bag = os.path.join(out, "run.bag")
            cmd = [rospy.get_param("~generator"), rospy.get_param("~world"), bag,
                   "--furniture", str(rospy.get_param("~furniture", 0)), "--duration", str(cls.duration),
                   "--kidnap-time", str(cls.kidnap), "--start", str(rospy.get_param("~start_index", 0)),
                   "--seed", str(rospy.get_param("~seed", 1))]
            subprocess.run(cmd, check=True)
        # GMCL must have its map before the bag starts.
        deadline = time.time() + 60.0
        while time.time() < deadline and not any(s.message != "waiting for a map" for s in cls.rec.gmcl_status):
            time.sleep(0.1)
        # -d 1: let the subscribers connect after each advertise before the first message goes out.
        play = subprocess.run(["rosbag", "play", "--clock", "-q", "-d", "1", "-r", str(rospy.get_param("~rate", 2.0)), bag],
                              stdout=subprocess.DEVNULL)
        time.sleep(1.5)
        cls.play_code = play.returncode
        cls.kidnap_stamp = cls.start + cls.kidnap
        cls.print_timeline()

    @classmethod
    def print_timeline(cls):
        rec = cls.rec
        events = [(h[0], "hand-off (error %s m)" % (None if rec.error(h) is None else round(rec.error(h), 3)))
                  for h in rec.handoffs]
        for name, store in (("gmcl", rec.gmcl_status), ("graph", rec.graph_status)):
            last = None
            for m in store:
                key = (m.state, m.publishing_tf)
                if key != last:
                    events.append((m.header.stamp.to_sec(), "%s status %d publishing_tf %d: %s" % (
                        name, m.state, m.publishing_tf, m.message)))
                last = key
        events.append((cls.kidnap_stamp, "KIDNAPPING"))
        for t, what in sorted(events):
            print("  t %7.2f  %s" % (t - cls.start, what), file=sys.stderr)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.work, ignore_errors=True)

    def test_bag_played(self):
        self.assertEqual(self.play_code, 0)
        self.assertGreater(len(self.rec.truth), 100)

    def test_global_localization_converges_within_half_a_metre(self):
        before = [p for p in self.rec.gmcl_poses if p[0] < self.kidnap_stamp]
        self.assertTrue(before, "no gmcl_pose before the kidnapping")
        # The first estimate from which on GMCL stays within 0.5 m until the kidnapping.
        converged = None
        for p in before:
            e = self.rec.error(p)
            if e is None:
                continue
            if e < 0.5:
                converged = converged or p[0]
            else:
                converged = None
        self.assertIsNotNone(converged, "GMCL never stayed within 0.5 m of the ground truth")
        print("converged %.2f s after the start" % (converged - self.start), file=sys.stderr)
        self.assertLess(converged - self.start, 15.0)

    def accepted(self, begin, end):
        """Hand-offs in [begin, end) the graph localizer answered with TRACKING (before the next hand-off)."""
        hs = [h for h in self.rec.handoffs if begin <= h[0] < end]
        out = []
        for i, h in enumerate(hs):
            nxt = hs[i + 1][0] if i + 1 < len(hs) else float("inf")
            if any(s.state == LocalizationStatus.TRACKING and h[0] <= s.header.stamp.to_sec() < nxt
                   for s in self.rec.graph_status):
                out.append(h)
        if len(out) != len(hs):
            print("%d hand-off(s) in [%.1f, %.1f) s rejected by the graph localizer" % (
                len(hs) - len(out), begin - self.start, end - self.start), file=sys.stderr)
        return out

    def test_hands_off_once_before_the_kidnapping_within_half_a_metre(self):
        before = self.accepted(0.0, self.kidnap_stamp)
        self.assertEqual(len(before), 1, "accepted hand-offs before the kidnapping: %d" % len(before))
        h = before[0]
        self.assertLess(self.rec.error(h), 0.5)
        cov = h[4]
        self.assertTrue(cov[0] < 0.05 and cov[7] < 0.05 and cov[35] < 0.05, "covariance %s" % (cov,))

    def test_goes_dormant_after_the_handoff(self):
        dormant = [s for s in self.rec.gmcl_status if s.state == LocalizationStatus.DORMANT]
        self.assertTrue(dormant)
        self.assertTrue(all(not s.publishing_tf for s in dormant))

    def test_exactly_one_node_publishes_map_to_odom(self):
        callers = [m[0] for m in self.rec.map_odom]
        self.assertTrue(callers)
        runs = [callers[0]] + [b for a, b in zip(callers, callers[1:]) if a != b]
        # GMCL, the graph localizer after the hand-off, GMCL after the kidnapping, the graph localizer again.
        print("map -> odom publishers in turn: %s" % runs, file=sys.stderr)
        self.assertEqual(len(set(runs)), 2)
        self.assertEqual(len(runs), 4, "publisher runs %s" % runs)
        self.assertNotIn("fake", runs[0])

    def test_no_map_to_odom_jump_at_the_handoff(self):
        m = self.rec.map_odom
        switches = [(a, b) for a, b in zip(m, m[1:]) if a[0] != b[0] and "fake" in b[0]]
        self.assertEqual(len(switches), 2)
        for a, b in switches:
            jump = math.hypot(a[2] - b[2], a[3] - b[3])
            turn = abs(angle_diff(a[4], b[4]))
            print("hand-off switch: jump %.4f m, %.4f deg" % (jump, math.degrees(turn)), file=sys.stderr)
            self.assertLess(jump, 0.05)
            self.assertLess(turn, math.radians(1.0))

    def test_recovers_from_the_kidnapping(self):
        lost = [s for s in self.rec.graph_status if s.state == LocalizationStatus.LOST]
        self.assertTrue(lost, "the fake graph localizer never reported LOST")
        after = self.accepted(self.kidnap_stamp, float("inf"))
        self.assertEqual(len(after), 1, "accepted hand-offs after the kidnapping: %d" % len(after))
        self.assertLess(self.rec.error(after[0]), 0.5)
        print("relocalized and handed off %.2f s after the kidnapping" % (after[0][0] - self.kidnap_stamp),
              file=sys.stderr)
        self.assertEqual(self.rec.graph_status[-1].state, LocalizationStatus.TRACKING)
        self.assertEqual(self.rec.gmcl_status[-1].state, LocalizationStatus.DORMANT)


if __name__ == "__main__":
    rostest.rosrun(PKG, "test_scenario", ScenarioTest, sys.argv)
