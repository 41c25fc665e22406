#!/usr/bin/python3
"""The GMCL nodelet on bad input: a map with no free space, NaN / Inf / empty scans, a scan whose frame has no
transform, an initialpose in the wrong frame. Each is logged naming the input and skipped; the nodelet (and
its manager) stay up and localize once good input arrives."""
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

    @classmethod
    def publish_odom(cls, _):
        if rospy.is_shutdown():
            return
        t = TransformStamped()
        t.header.stamp = rospy.Time.now()
        t.header.frame_id, t.child_frame_id = "odom", "base_link"
        t.transform.rotation.w = 1.0
        cls.tf.sendTransform(t)

    @staticmethod
    def wait_for(condition, timeout):
        deadline = time.time() + timeout
        while time.time() < deadline and not condition():
            time.sleep(0.05)
        return condition()

    def scan(self, ranges, frame="laser"):
        s = LaserScan()
        s.header.stamp = rospy.Time.now() - rospy.Duration(0.1)  # odometry exists for that time
        s.header.frame_id = frame
        s.angle_min, s.angle_increment = -0.75 * math.pi, 1.5 * math.pi / 540
        s.angle_max = s.angle_min + 540 * s.angle_increment
        s.range_min, s.range_max = 0.06, 10.0
        s.ranges = ranges
        self.scan_pub.publish(s)

    def logged(self, *fragments):
        return self.wait_for(lambda: any(all(f in m for f in fragments) for m in self.logs), 10.0)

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
        good_pose = PoseWithCovarianceStamped()
        good_pose.header.frame_id = "map"
        good_pose.header.stamp = rospy.Time.now()
        good_pose.pose.pose.position.x, good_pose.pose.pose.position.y = TRUE_POSE[0] + 0.2, TRUE_POSE[1] - 0.15
        good_pose.pose.pose.orientation.z = math.sin((TRUE_POSE[2] + 0.05) / 2)
        good_pose.pose.pose.orientation.w = math.cos((TRUE_POSE[2] + 0.05) / 2)
        good_pose.pose.covariance[0] = good_pose.pose.covariance[7] = 0.05
        good_pose.pose.covariance[35] = 0.02
        self.pose_pub.publish(good_pose)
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


if __name__ == "__main__":
    rostest.rosrun(PKG, "test_bad_input", BadInputTest, sys.argv)
