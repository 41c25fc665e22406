#!/usr/bin/python3
"""The GMCL nodelet on bad input: a map with no free space, NaN / Inf / negative / empty scans, a scan whose frame
has no transform, an impossible angle_increment, an initialpose in the wrong frame. Each is logged naming the input
and skipped; the nodelet (and its manager) stay up and localize once good input arrives. A change of beam count and
a jump of the odometry are survived: the pose stays (or comes back) on the truth."""
import math
import sys
import time
import unittest

import rospy
import rostest
import tf2_ros
from geometry_msgs.msg import PoseWithCovarianceStamped, TransformStamped
from graph_localizer.msg import LocalizationStatus
from nav_msgs.msg import OccupancyGrid
from rosgraph_msgs.msg import Log
from sensor_msgs.msg import LaserScan
from std_srvs.srv import Empty

PKG = "gmcl_handoff"
RES = 0.05
W, H = 4.0, 6.0  # the good map: a free W x H m room with walls, origin at its lower-left outer corner
TRUE_POSE = (1.6, 2.5, 0.4)  # base_link in the room's map frame


def room_map(free):
    g = OccupancyGrid()
    g.header.frame_id = "map"
    g.info.resolution = RES
    g.info.width, g.info.height = int((W + 1.0) / RES), int((H + 1.0) / RES)
    g.info.origin.position.x = g.info.origin.position.y = -0.5
    g.info.origin.orientation.w = 1.0
    data = []
    for y in range(g.info.height):
        for x in range(g.info.width):
            wx, wy = -0.5 + (x + 0.5) * RES, -0.5 + (y + 0.5) * RES
            inside = 0 < wx < W and 0 < wy < H
            near = -0.2 < wx < W + 0.2 and -0.2 < wy < H + 0.2
            data.append(0 if inside and free else 100 if near or not free else -1)
    g.data = data
    return g


def room_ranges(pose, angles, rmax):
    out = []
    for a in angles:
        t = pose[2] + a
        dx, dy = math.cos(t), math.sin(t)
        r = min((W - pose[0]) / dx if dx > 1e-9 else (-pose[0]) / dx if dx < -1e-9 else 1e9,
                (H - pose[1]) / dy if dy > 1e-9 else (-pose[1]) / dy if dy < -1e-9 else 1e9)
        out.append(r if r < rmax else float("inf"))
    return out


class BadInputTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_bad_input")
        cls.logs = []
        cls.poses = []
        cls.status = []
        rospy.Subscriber("/rosout", Log, lambda m: cls.logs.append(m.msg), queue_size=1000)
        rospy.Subscriber("gmcl_pose", PoseWithCovarianceStamped, lambda m: cls.poses.append(m), queue_size=100)
        rospy.Subscriber("gmcl/status", LocalizationStatus, lambda m: cls.status.append(m), queue_size=100)
        cls.map_pub = rospy.Publisher("map", OccupancyGrid, queue_size=1, latch=True)
        cls.scan_pub = rospy.Publisher("scan", LaserScan, queue_size=10)
        cls.pose_pub = rospy.Publisher("initialpose", PoseWithCovarianceStamped, queue_size=1, latch=True)
        cls.tf = tf2_ros.TransformBroadcaster()
        cls.static_tf = tf2_ros.StaticTransformBroadcaster()
        t = TransformStamped()
        t.header.stamp = rospy.Time.now()
        t.header.frame_id, t.child_frame_id = "base_link", "laser"
        t.transform.rotation.w = 1.0
        cls.static_tf.sendTransform(t)
        rospy.Timer(rospy.Duration(0.05), cls.publish_odom)
        cls.wait_for(lambda: cls.status, 30.0)

    odom = (0.0, 0.0, 0.0)  # odom -> base_link (x, y, yaw): the robot stands still; a change is an odometry jump

    @classmethod
    def publish_odom(cls, _):
        if rospy.is_shutdown():
            return
        t = TransformStamped()
        t.header.stamp = rospy.Time.now()
        t.header.frame_id, t.child_frame_id = "odom", "base_link"
        t.transform.translation.x, t.transform.translation.y = cls.odom[0], cls.odom[1]
        t.transform.rotation.z, t.transform.rotation.w = math.sin(cls.odom[2] / 2), math.cos(cls.odom[2] / 2)
        cls.tf.sendTransform(t)

    @staticmethod
    def wait_for(condition, timeout):
        deadline = time.time() + timeout
        while time.time() < deadline and not condition():
            time.sleep(0.05)
        return condition()

    def scan(self, ranges, frame="laser", angle_increment=1.5 * math.pi / 540):
        s = LaserScan()
        s.header.stamp = rospy.Time.now() - rospy.Duration(0.1)  # odometry exists for that time
        s.header.frame_id = frame
        s.angle_min, s.angle_increment = -0.75 * math.pi, angle_increment
        s.angle_max = s.angle_min + max(0, len(ranges) - 1) * s.angle_increment
        s.range_min, s.range_max = 0.06, 10.0
        s.ranges = ranges
        self.scan_pub.publish(s)

    def logged(self, *fragments, since=0):
        """A message holding all fragments arrived (among the messages from index `since` on)."""
        return self.wait_for(lambda: any(all(f in m for f in fragments) for m in self.logs[since:]), 10.0)

    def error(self):
        """Distance of the last gmcl_pose from the truth."""
        p = self.poses[-1].pose.pose.position
        return math.hypot(p.x - TRUE_POSE[0], p.y - TRUE_POSE[1])

    def updates(self, ranges, n, angle_increment=1.5 * math.pi / 540):
        """n scans, each with a no-motion update (the robot stands still); True if gmcl_pose followed them."""
        before = len(self.poses)
        for _ in range(n):
            self.scan(ranges, angle_increment=angle_increment)
            time.sleep(0.1)
            self.alive()
        return self.wait_for(lambda: len(self.poses) > before + n // 3, 10.0)

    def localize_at_truth(self):
        pose = PoseWithCovarianceStamped()
        pose.header.frame_id = "map"
        pose.header.stamp = rospy.Time.now()
        pose.pose.pose.position.x, pose.pose.pose.position.y = TRUE_POSE[0] + 0.2, TRUE_POSE[1] - 0.15
        pose.pose.pose.orientation.z = math.sin((TRUE_POSE[2] + 0.05) / 2)
        pose.pose.pose.orientation.w = math.cos((TRUE_POSE[2] + 0.05) / 2)
        pose.pose.covariance[0] = pose.pose.covariance[7] = 0.05
        pose.pose.covariance[35] = 0.02
        self.pose_pub.publish(pose)

    def alive(self):
        rospy.wait_for_service("request_nomotion_update", 5.0)
        rospy.ServiceProxy("request_nomotion_update", Empty)()
        return True

    def test_bad_input_is_logged_skipped_and_survived(self):
        angles = [-0.75 * math.pi + i * 1.5 * math.pi / 540 for i in range(541)]
        good = room_ranges(TRUE_POSE, angles, 10.0)

        # A map without free space: the global localization cannot spread.
        self.map_pub.publish(room_map(free=False))
        self.assertTrue(self.logged("gmcl: map from topic map"))
        for _ in range(3):
            self.scan(good)
            time.sleep(0.2)
        self.assertTrue(self.logged("skipped", "no free space"), "no message about the map without free space")
        self.assertTrue(self.alive())

        # The good map (GMCL starts a global localization on it).
        self.map_pub.publish(room_map(free=True))
        time.sleep(0.5)
        for name, ranges in (("NaN", [float("nan")] * 541), ("Inf", [float("inf")] * 541), ("empty", [])):
            self.scan(ranges)
            time.sleep(0.3)
        self.assertTrue(self.logged("skipped", "beams are returns"), "no message about the NaN / Inf scans")
        self.assertTrue(self.logged("skipped", "no beams"), "no message about the empty scan")
        self.scan(good, frame="ghost_laser")
        for _ in range(12):  # the scan waits for its transform until newer scans push it out of the queue
            self.scan(good)
            time.sleep(0.1)
        self.assertTrue(self.logged("ghost_laser"), "no message naming the frame without a transform")

        wrong = PoseWithCovarianceStamped()
        wrong.header.frame_id = "odom"
        wrong.header.stamp = rospy.Time.now()
        wrong.pose.pose.orientation.w = 1.0
        self.pose_pub.publish(wrong)
        self.assertTrue(self.logged("ignoring initialpose in frame 'odom'"))
        self.assertTrue(self.alive())

        # Good input again: an initial pose in the map frame (the room is symmetric under a half turn, so
        # a global localization could not tell), then scans with no-motion updates.
        self.localize_at_truth()
        self.assertTrue(self.logged("gmcl: initial pose"))
        before = len(self.poses)
        for _ in range(15):
            self.scan(good)
            time.sleep(0.1)
            self.alive()  # request_nomotion_update: the robot stands still
        self.assertTrue(self.wait_for(lambda: len(self.poses) > before + 5, 10.0), "no gmcl_pose after good scans")
        p = self.poses[-1].pose.pose.position
        print("pose after good scans: %.2f %.2f (truth %.2f %.2f)" % (p.x, p.y, TRUE_POSE[0], TRUE_POSE[1]),
              file=sys.stderr)
        self.assertLess(math.hypot(p.x - TRUE_POSE[0], p.y - TRUE_POSE[1]), 0.1)

    def test_scan_geometry_changes_and_odometry_jumps(self):
        angles = [-0.75 * math.pi + i * 1.5 * math.pi / 540 for i in range(541)]
        good = room_ranges(TRUE_POSE, angles, 10.0)
        since = len(self.logs)
        self.map_pub.publish(room_map(free=True))
        self.assertTrue(self.logged("gmcl: map from topic map", since=since))
        time.sleep(0.5)
        since = len(self.logs)
        self.localize_at_truth()
        self.assertTrue(self.logged("gmcl: initial pose", since=since))
        self.assertTrue(self.updates(good, 15), "no gmcl_pose after good scans")
        self.assertLess(self.error(), 0.1)

        # Negative ranges only (each kind of problem is logged at once, then at most every 5 s: NaN and Inf scans
        # of the other test share this one's message).
        time.sleep(5.2)
        since = len(self.logs)
        for _ in range(3):
            self.scan([-1.0] * 541)
            time.sleep(0.2)
        self.assertTrue(self.logged("skipped", "negative", since=since), "no message about the negative ranges")

        # An impossible angle_increment: NaN, 0, or 541 beams spread over 810 degrees.
        for increment, words in ((float("nan"), "angle_increment is not finite"), (0.0, "angle_increment is 0"),
                                 (4.5 * math.pi / 540, "covers more than 360 degrees")):
            since = len(self.logs)
            self.scan(good, angle_increment=increment)
            self.assertTrue(self.logged("skipped", words, since=since), "no message about %s" % words)
        self.assertTrue(self.updates(good, 10))
        self.assertLess(self.error(), 0.1, "the pose moved after the scans with a wrong angle_increment")

        # The driver halves the beam count (every other beam, twice the increment), then restores it.
        since = len(self.logs)
        self.assertTrue(self.updates(good[::2], 15, angle_increment=3.0 * math.pi / 540))
        self.assertLess(self.error(), 0.1, "lost the pose at 271 instead of 541 beams")
        self.assertTrue(self.updates(good, 10))
        self.assertLess(self.error(), 0.1, "lost the pose back at 541 beams")
        self.assertFalse(any("skipped" in m for m in self.logs[since:]), self.logs[since:])

        # The odometry jumps by 0.5 m and 0.3 rad while the robot stands still (a glitch or a reset of the wheel
        # odometry): GMCL takes it as motion, as AMCL does, and its scans pull it back onto the truth.
        try:
            type(self).odom = (0.5, 0.0, 0.3)
            time.sleep(0.3)
            errors = []
            for _ in range(10):
                self.assertTrue(self.updates(good, 5))
                errors.append(self.error())
                if errors[-1] < 0.1:
                    break
            print("errors after the odometry jump: %s" % ["%.2f" % e for e in errors], file=sys.stderr)
            self.assertLess(errors[-1], 0.1, "not back on the truth after the odometry jump")
        finally:
            type(self).odom = (0.0, 0.0, 0.0)
        self.assertTrue(self.alive())


if __name__ == "__main__":
    rostest.rosrun(PKG, "test_bad_input", BadInputTest, sys.argv)
