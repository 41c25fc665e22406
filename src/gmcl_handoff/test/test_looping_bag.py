#!/usr/bin/python3
"""GMCL on a bag played twice with --clock (time goes back at the second play, as with `rosbag play -l`):
it restarts global localization at the jump, keeps updating through the second play and ends on the truth.
"""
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

PKG = "gmcl_handoff"


class LoopingBagTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_looping_bag")
        cls.plays = [[]]   # per play: (stamp [s], x, y) of gmcl_pose
        cls.truth = {}     # stamp (ns) -> (x, y)
        cls.status = []
        rospy.Subscriber("gmcl_pose", PoseWithCovarianceStamped, cls.on_pose, queue_size=100)
        rospy.Subscriber("ground_truth", PoseStamped, cls.on_truth, queue_size=1000)
        rospy.Subscriber("gmcl/status", LocalizationStatus, lambda m: cls.status.append(m), queue_size=100)
        cls.work = tempfile.mkdtemp(prefix="gmcl_loop_")
        bag = os.path.join(cls.work, "run.bag")
        subprocess.run([rospy.get_param("~generator"), rospy.get_param("~world"), bag, "--duration", "30",
                        "--start", "450", "--seed", "2"], check=True)
        deadline = time.time() + 60.0
        while time.time() < deadline and not any(s.message != "waiting for a map" for s in cls.status):
            time.sleep(0.1)
        cls.codes = []
        for k in range(2):
            if k:
                cls.plays.append([])
            cls.codes.append(subprocess.run(["rosbag", "play", "--clock", "-q", "-d", "1", "-r", "2", bag],
                                            stdout=subprocess.DEVNULL).returncode)
            time.sleep(1.5)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.work, ignore_errors=True)

    @classmethod
    def on_pose(cls, msg):
        cls.plays[-1].append((msg.header.stamp.to_sec(), msg.pose.pose.position.x, msg.pose.pose.position.y))

    @classmethod
    def on_truth(cls, msg):
        cls.truth[msg.header.stamp.to_nsec()] = (msg.pose.position.x, msg.pose.position.y)

    def error(self, pose):
        t = self.truth.get(int(round(pose[0] * 1e9)))
        return None if t is None else math.hypot(pose[1] - t[0], pose[2] - t[1])

    def test_both_plays_localize_to_the_end(self):
        self.assertEqual(self.codes, [0, 0])
        n = [len(p) for p in self.plays]
        print("gmcl_pose updates per play: %s" % n)
        self.assertGreater(n[0], 40)
        # The second play updates as often as the first (stale odometry made most steps fail before).
        self.assertGreaterEqual(n[1], 0.8 * n[0])
        for k, play in enumerate(self.plays):
            errors = [e for e in (self.error(p) for p in play[-10:]) if e is not None]
            self.assertTrue(errors, "play %d: no estimate matched to the truth" % k)
            print("play %d: error over the last 10 updates max %.3f m" % (k, max(errors)))
            self.assertLess(max(errors), 0.15)


if __name__ == "__main__":
    rostest.rosrun(PKG, "looping_bag", LoopingBagTest, sys.argv)
