#!/usr/bin/python3
"""A stand-in for the graph localizer that speaks the hand-off protocol (graph_localizer/LocalizationStatus).

On handoff/pose it "aligns" for ~delay s: a hand-off more than ~align_tolerance m from the simulator's ground
truth is rejected (INITIALIZING, then LOST), as a scan matcher would fail there; otherwise it reports TRACKING
(publishing_tf false), and once gmcl/status says
publishing_tf false it publishes map -> odom starting exactly from the hand-off pose, converging smoothly
towards the simulator's ground truth. When its pose is more than ~lost_distance m from the ground truth (a
kidnapping) it stops publishing and reports LOST (publishing_tf false). The real graph localizer replaces it.
"""
import math
import threading

import rospy
import tf2_ros
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped, TransformStamped
from graph_localizer.msg import LocalizationStatus


def yaw_of(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def compose(a, b):
    c, s = math.cos(a[2]), math.sin(a[2])
    return (a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], math.atan2(math.sin(a[2] + b[2]), math.cos(a[2] + b[2])))


def inverse(a):
    c, s = math.cos(a[2]), math.sin(a[2])
    return (-c * a[0] - s * a[1], s * a[0] - c * a[1], -a[2])


class FakeGraphLocalizer:
    def __init__(self):
        self.delay = rospy.get_param("~delay", 1.0)
        self.lost_distance = rospy.get_param("~lost_distance", 1.0)
        self.align_tolerance = rospy.get_param("~align_tolerance", 0.5)
        self.gain = rospy.get_param("~gain", 0.05)
        self.buffer = tf2_ros.Buffer(rospy.Duration(30.0))
        self.listener = tf2_ros.TransformListener(self.buffer)
        self.broadcaster = tf2_ros.TransformBroadcaster()
        self.status_pub = rospy.Publisher("graph_localizer/status", LocalizationStatus, queue_size=2, latch=True)
        self.state = LocalizationStatus.IDLE
        self.publishing = False
        self.map_to_odom = None
        self.handoff_time = None
        self.truth = None
        self.truth_stamp = rospy.Time(0)
        self.gmcl_publishing = True
        # rospy runs each subscriber and the timer in its own thread: one lock around the state machine (a
        # rejected hand-off seen half-way by tick() was once reported TRACKING).
        self.lock = threading.Lock()
        rospy.Subscriber("handoff/pose", PoseWithCovarianceStamped, self.on_handoff)
        rospy.Subscriber("gmcl/status", LocalizationStatus, self.on_gmcl_status)
        rospy.Subscriber("ground_truth", PoseStamped, self.on_truth)
        self.publish_status("waiting for a hand-off")
        rospy.Timer(rospy.Duration(0.05), self.tick)

    def publish_status(self, message, pose=None, state=None):
        s = LocalizationStatus()
        s.header.stamp = rospy.Time.now()
        s.header.frame_id = "map"
        s.state = self.state if state is None else state
        s.publishing_tf = self.publishing
        s.match_score = 1.0 if s.state == LocalizationStatus.TRACKING else 0.0
        s.localizer = "graph_localizer"
        s.message = message
        if pose is not None:
            s.pose.pose.position.x, s.pose.pose.position.y = pose[0], pose[1]
            s.pose.pose.orientation.z, s.pose.pose.orientation.w = math.sin(pose[2] / 2), math.cos(pose[2] / 2)
        self.status_pub.publish(s)

    def odom_at(self, stamp):
        t = self.buffer.lookup_transform("odom", "base_link", stamp, rospy.Duration(0.5))
        return (t.transform.translation.x, t.transform.translation.y, yaw_of(t.transform.rotation))

    def on_handoff(self, msg):
        with self.lock:
            self.handle_handoff(msg)

    def handle_handoff(self, msg):
        if self.state == LocalizationStatus.TRACKING:
            return
        p = msg.pose.pose
        try:
            odom = self.odom_at(msg.header.stamp)
        except tf2_ros.TransformException as e:
            rospy.logwarn("fake graph localizer: no odometry at the hand-off stamp: %s", e)
            return
        # map -> odom = (map -> base at the hand-off) * (odom -> base at the same time)^-1
        pose = (p.position.x, p.position.y, yaw_of(p.orientation))
        if self.truth is not None and math.hypot(pose[0] - self.truth[0], pose[1] - self.truth[1]) > self.align_tolerance:
            # The real one would fail to match the scan against the submaps there.
            self.publish_status("aligning the hand-off", state=LocalizationStatus.INITIALIZING)
            self.state = LocalizationStatus.LOST
            self.publish_status("could not align the hand-off", pose)
            return
        self.map_to_odom = compose(pose, inverse(odom))
        self.handoff_time = rospy.Time.now()
        self.state = LocalizationStatus.INITIALIZING
        self.publish_status("aligning the hand-off")

    def on_gmcl_status(self, msg):
        self.gmcl_publishing = msg.publishing_tf

    def on_truth(self, msg):
        self.truth = (msg.pose.position.x, msg.pose.position.y, yaw_of(msg.pose.orientation))
        self.truth_stamp = msg.header.stamp

    def tick(self, _):
        with self.lock:
            self.step()

    def step(self):
        now = rospy.Time.now()
        if self.state == LocalizationStatus.INITIALIZING and (now - self.handoff_time).to_sec() >= self.delay:
            self.state = LocalizationStatus.TRACKING
            self.publish_status("aligned; waiting for GMCL to release map -> odom")
        if self.state != LocalizationStatus.TRACKING:
            return
        if not self.publishing:
            if self.gmcl_publishing:
                return
            self.publishing = True
            self.publish_status("tracking")
        try:
            odom = self.odom_at(self.truth_stamp)  # odometry and ground truth of the same instant
        except tf2_ros.TransformException:
            return
        pose = compose(self.map_to_odom, odom)
        if self.truth is not None and math.hypot(pose[0] - self.truth[0], pose[1] - self.truth[1]) > self.lost_distance:
            self.publishing = False
            self.state = LocalizationStatus.LOST
            self.publish_status("lost: the scan no longer matches the submaps", pose)
            return
        t = TransformStamped()
        t.header.stamp = now + rospy.Duration(0.1)
        t.header.frame_id, t.child_frame_id = "map", "odom"
        t.transform.translation.x, t.transform.translation.y = self.map_to_odom[0], self.map_to_odom[1]
        t.transform.rotation.z, t.transform.rotation.w = math.sin(self.map_to_odom[2] / 2), math.cos(self.map_to_odom[2] / 2)
        self.broadcaster.sendTransform(t)
        if self.truth is not None:
            # Converge smoothly towards the true map -> odom (the first transform was GMCL's exactly).
            target = compose(self.truth, inverse(odom))
            dyaw = math.atan2(math.sin(target[2] - self.map_to_odom[2]), math.cos(target[2] - self.map_to_odom[2]))
            self.map_to_odom = (self.map_to_odom[0] + self.gain * (target[0] - self.map_to_odom[0]),
                                self.map_to_odom[1] + self.gain * (target[1] - self.map_to_odom[1]),
                                self.map_to_odom[2] + self.gain * dyaw)

if __name__ == "__main__":
    rospy.init_node("fake_graph_localizer")
    FakeGraphLocalizer()
    rospy.spin()
