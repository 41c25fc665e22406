#!/usr/bin/python3
"""A fake localizer for the bench's tests: republishes /ground_truth, offset by a known amount, as a
PoseWithCovarianceStamped (the interface of gmcl_pose / graph_pose), stamped like the truth.

~offset_x, ~offset_y [m] (map frame), ~offset_yaw [rad]: the known error.
~lost_for [s]: for that long after the first truth it reports a pose 3 m off (a global localizer that
has not converged yet), then the offset one.
~die_after [s]: exits with an error that long after the first truth (a crashing localizer), 0 = never.
It also subscribes /scan, as a real localizer would (the bench starts playback once /scan has a subscriber).
"""
import math
import os

import rospy
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from sensor_msgs.msg import LaserScan


def main():
    rospy.init_node("fake_localizer")
    dx = rospy.get_param("~offset_x", 0.0)
    dy = rospy.get_param("~offset_y", 0.0)
    dyaw = rospy.get_param("~offset_yaw", 0.0)
    lost_for = rospy.get_param("~lost_for", 0.0)
    die_after = rospy.get_param("~die_after", 0.0)
    pub = rospy.Publisher("pose", PoseWithCovarianceStamped, queue_size=100)
    first = []

    def on_truth(msg):
        t = msg.header.stamp.to_sec()
        if not first:
            first.append(t)
        q = msg.pose.orientation
        yaw = math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z)) + dyaw
        out = PoseWithCovarianceStamped()
        out.header.stamp = msg.header.stamp
        out.header.frame_id = "map"
        if die_after > 0 and t - first[0] >= die_after:
            rospy.logfatal("fake_localizer: dying as configured (die_after=%.1f s)", die_after)
            os._exit(3)  # a crash: no clean shutdown
        lost = t - first[0] < lost_for
        out.pose.pose.position.x = msg.pose.position.x + (3.0 if lost else dx)
        out.pose.pose.position.y = msg.pose.position.y + (0.0 if lost else dy)
        out.pose.pose.orientation.z = math.sin(yaw / 2)
        out.pose.pose.orientation.w = math.cos(yaw / 2)
        out.pose.covariance[0] = out.pose.covariance[7] = 0.01
        out.pose.covariance[35] = 0.001
        pub.publish(out)

    rospy.Subscriber("/ground_truth", PoseStamped, on_truth, queue_size=1000)
    rospy.Subscriber("/scan", LaserScan, lambda msg: None, queue_size=1)
    rospy.spin()


if __name__ == "__main__":
    main()
