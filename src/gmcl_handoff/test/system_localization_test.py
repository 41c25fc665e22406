#!/usr/bin/python3
"""The whole system (launch/localization.launch) on a simulated bench run, on this rostest's own master.

Makes the run with the scenario bench (bench/run: the IFC model's as-designed map, the as-built world of the
scenario with furniture, walking people, the simulated bag with /ground_truth), the pose-graph map with
ogm2pgbm, starts localization.launch (one nodelet manager: map server, GMCL, graph localizer), plays the bag
with --clock and checks: the hand-off happened (GMCL dormant, the graph localizer tracking), exactly one node
publishes map -> odom at any time, the graph localizer's error after the hand-off is within its target, and
no node died.
"""
import math
import os
import subprocess
import sys
import tempfile
import time
import unittest

import rosgraph
import rospy
import rostest
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from graph_localizer.msg import LocalizationStatus
from tf2_msgs.msg import TFMessage

from system_common import (NODES, bench_run, node_alive, remove_work, scan_subscribed, start_localization, stop_group,
                           yaw_of)

PKG = "gmcl_handoff"


class Recorder:
    """Everything the checks need, as it arrives."""

    def __init__(self):
        self.map_odom = []     # (stamp [ns], x, y, yaw), in receipt order
        self.graph_poses = []  # (stamp [ns], x, y, yaw)
        self.handoffs = []
        self.truth = {}        # stamp (ns) -> (x, y)
        self.gmcl_status, self.graph_status = [], []
        self.flags = []        # (who, publishing_tf) of every status message, in receipt order
        rospy.Subscriber("/tf", TFMessage, self.on_tf, queue_size=2000)
        rospy.Subscriber("/graph_pose", PoseWithCovarianceStamped, self.on_pose(self.graph_poses), queue_size=500)
        rospy.Subscriber("/handoff/pose", PoseWithCovarianceStamped, self.on_pose(self.handoffs), queue_size=10)
        rospy.Subscriber("/ground_truth", PoseStamped, self.on_truth, queue_size=2000)
        rospy.Subscriber("/gmcl/status", LocalizationStatus, self.on_status("gmcl", self.gmcl_status), queue_size=100)
        rospy.Subscriber("/graph_localizer/status", LocalizationStatus,
                         self.on_status("graph_localizer", self.graph_status), queue_size=100)

    def on_status(self, who, store):
        def callback(msg):
            store.append(msg)
            self.flags.append((who, msg.publishing_tf))
        return callback

    def on_tf(self, msg):
        # Both localizers run in one nodelet manager, so the callerid does not tell them apart; they would both
        # stamp map -> odom with the same scan stamp + transform_tolerance, so two publishers show as repeated stamps.
        for t in msg.transforms:
            if t.header.frame_id.lstrip("/") == "map" and t.child_frame_id.lstrip("/") == "odom":
                self.map_odom.append((t.header.stamp.to_nsec(), t.transform.translation.x, t.transform.translation.y,
                                      yaw_of(t.transform.rotation)))

    @staticmethod
    def on_pose(store):
        def callback(msg):
            p = msg.pose.pose
            store.append((msg.header.stamp.to_nsec(), p.position.x, p.position.y, yaw_of(p.orientation)))
        return callback

    def on_truth(self, msg):
        self.truth[msg.header.stamp.to_nsec()] = (msg.pose.position.x, msg.pose.position.y)

    def error(self, pose):
        t = self.truth.get(pose[0])
        return None if t is None else math.hypot(pose[1] - t[0], pose[2] - t[1])


class SystemTest(unittest.TestCase):
    rec = None

    @classmethod
    def setUpClass(cls):
        rospy.init_node("system_localization_test")
        cls.work, cls.launch = None, None
        try:
            cls.run_system()
        except BaseException:
            stop_group(cls.launch)
            remove_work(cls.work, "system test")
            raise

    @classmethod
    def run_system(cls):
        workspace = rospy.get_param("~workspace")
        scenario = rospy.get_param("~scenario", "S2-2")
        cls.max_rmse = rospy.get_param("~max_rmse", 0.05)
        cls.max_final = rospy.get_param("~max_final_error", 2.0 * cls.max_rmse)
        cls.work = tempfile.mkdtemp(prefix="system_test_")
        # 1. The run: as-built world, people, simulated bag (the bench's generator; odometry is its cheap method),
        # and the pose-graph map.
        map_yaml, pbstream, bag = bench_run(workspace, rospy.get_param("~ifc"), scenario,
                                            rospy.get_param("~duration", 60.0), cls.work,
                                            seed=rospy.get_param("~seed", 1),
                                            storey=rospy.get_param("~storey", "Erdgeschoss"))

        # 2. The system, on this test's master, logs beside the run.
        cls.rec = Recorder()
        cls.launch = start_localization(workspace, map_yaml, pbstream, os.path.join(cls.work, "localization.log"),
                                        seed=rospy.get_param("~gmcl_seed", 1))
        master = rosgraph.Master("/system_localization_test")
        deadline = time.time() + 60.0
        while time.time() < deadline and not scan_subscribed(master):
            time.sleep(0.2)
        cls.startup_ok = scan_subscribed(master)
        while time.time() < deadline and not any(s.message != "waiting for a map" for s in cls.rec.gmcl_status):
            time.sleep(0.2)
        # 3. Playback; the localizers never see /ground_truth (only this test subscribes to it).
        play = subprocess.run(["rosbag", "play", "--clock", "-q", "-d", "1", "-r", str(rospy.get_param("~rate", 1.0)),
                               bag], stdout=subprocess.DEVNULL)
        time.sleep(2.0)
        cls.play_code = play.returncode
        cls.alive_nodes = [n for n in NODES if node_alive(master, n, "/system_localization_test")]
        cls.launch_running = cls.launch.poll() is None
        stop_group(cls.launch)
        cls.print_timeline()

    @classmethod
    def tearDownClass(cls):
        remove_work(cls.work, "system test")

    @classmethod
    def print_timeline(cls):
        rec = cls.rec
        t0 = min(rec.truth) * 1e-9 if rec.truth else 0.0
        events = [(h[0] * 1e-9, "hand-off, error %s m" % (None if rec.error(h) is None else round(rec.error(h), 3)))
                  for h in rec.handoffs]
        for name, store in (("gmcl", rec.gmcl_status), ("graph", rec.graph_status)):
            last = None
            for m in store:
                key = (m.state, m.publishing_tf)
                if key != last:
                    events.append((m.header.stamp.to_sec(), "%s state %d publishing_tf %d: %s" % (
                        name, m.state, m.publishing_tf, m.message)))
                last = key
        for t, what in sorted(events):
            print("  t %7.2f  %s" % (t - t0, what))

    def accepted_handoffs(self):
        """Hand-offs the graph localizer answered with TRACKING before the next hand-off."""
        hs, out = self.rec.handoffs, []
        for i, h in enumerate(hs):
            nxt = hs[i + 1][0] if i + 1 < len(hs) else float("inf")
            if any(s.state == LocalizationStatus.TRACKING and h[0] <= s.header.stamp.to_nsec() < nxt
                   for s in self.rec.graph_status):
                out.append(h)
        return out

    def test_system_started_and_bag_played(self):
        self.assertTrue(self.startup_ok, "nothing in the nodelet manager subscribed to /scan within 60 s")
        self.assertEqual(self.play_code, 0)
        self.assertGreater(len(self.rec.truth), 1000)

    def test_no_node_died(self):
        self.assertTrue(self.launch_running, "roslaunch localization.launch exited during the run")
        self.assertEqual(self.alive_nodes, NODES, "nodes not answering after the run: %s" %
                         sorted(set(NODES) - set(self.alive_nodes)))

    def test_handoff_happened(self):
        accepted = self.accepted_handoffs()
        self.assertTrue(accepted, "no hand-off answered with TRACKING (%d sent)" % len(self.rec.handoffs))
        self.assertTrue(any(s.state == LocalizationStatus.DORMANT for s in self.rec.gmcl_status), "GMCL never dormant")
        self.assertEqual(self.rec.graph_status[-1].state, LocalizationStatus.TRACKING)
        self.assertEqual(self.rec.gmcl_status[-1].state, LocalizationStatus.DORMANT)

    def test_exactly_one_map_to_odom_publisher_at_any_time(self):
        m = self.rec.map_odom
        self.assertGreater(len(m), 100, "map -> odom messages: %d" % len(m))
        # Never both: at every status message, at most one localizer says it publishes map -> odom.
        latest = {}
        both = 0
        for who, flag in self.rec.flags:
            latest[who] = flag
            both += all(latest.get(w, False) for w in ("gmcl", "graph_localizer"))
        self.assertEqual(both, 0, "status messages with both localizers publishing map -> odom: %d" % both)
        handed_over = [i for i in range(1, len(self.rec.flags)) if self.rec.flags[i] == ("graph_localizer", True)]
        self.assertTrue(handed_over, "the graph localizer never published map -> odom")
        self.assertTrue(any(f == ("gmcl", True) for f in self.rec.flags), "GMCL never published map -> odom")
        # Two publishers of the same scans would repeat stamps; one publisher goes forward in time.
        stamps = [s for s, _, _, _ in m]
        repeated = len(stamps) - len(set(stamps))
        backwards = sum(1 for a, b in zip(stamps, stamps[1:]) if b < a)
        print("map -> odom: %d messages, %d repeated stamps, %d going back" % (len(m), repeated, backwards))
        self.assertEqual(repeated, 0)
        self.assertEqual(backwards, 0)
        # And never none: no gap over 1 s of sim time once it started.
        gap = max((b - a) * 1e-9 for a, b in zip(stamps, stamps[1:]))
        self.assertLess(gap, 1.0, "map -> odom silent for %.2f s" % gap)

    def test_error_after_the_handoff_within_target(self):
        accepted = self.accepted_handoffs()
        self.assertTrue(accepted)
        after = [p for p in self.rec.graph_poses if p[0] >= accepted[0][0]]
        errors = [e for e in (self.rec.error(p) for p in after) if e is not None]
        self.assertGreater(len(errors), 100, "graph_pose estimates matched to the truth: %d" % len(errors))
        rmse = math.sqrt(sum(e * e for e in errors) / len(errors))
        # Where it ends: the median error of the last 2 s of estimates (one estimate in clutter is noisy).
        end = after[-1][0]
        tail = sorted(e for p, e in ((p, self.rec.error(p)) for p in after) if e is not None and p[0] >= end - 2e9)
        final = tail[len(tail) // 2]
        print("graph localizer after the hand-off: RMSE %.2f cm over %d estimates, final error %.2f cm (median of "
              "the last 2 s), max %.2f cm" % (rmse * 100, len(errors), final * 100, max(errors) * 100))
        # Where the error was largest: each second's worst estimate over 5 cm (sim time since the first truth).
        t0 = min(self.rec.truth) * 1e-9
        worst = {}
        for p in after:
            e = self.rec.error(p)
            if e is not None and e > 0.05:
                s = int(p[0] * 1e-9 - t0)
                worst[s] = max(worst.get(s, 0.0), e)
        if worst:
            print("  seconds with estimates over 5 cm off (worst): " +
                  ", ".join("t %d: %.1f cm" % (s, 100 * e) for s, e in sorted(worst.items())))
        self.assertLessEqual(rmse, self.max_rmse)
        self.assertLessEqual(final, self.max_final)


if __name__ == "__main__":
    rostest.rosrun(PKG, "system_localization", SystemTest, sys.argv)
