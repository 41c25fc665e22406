#!/usr/bin/python3
"""Storey switching of the whole system: scripts/build_maps.sh makes the FZK-Haus maps and pose-graph maps,
launch/localization.launch runs on the storey set, and one switch_storey call moves the map server, GMCL and
the graph localizer to the other storey together; a storey whose pose-graph map is missing is reported and
nothing dies."""
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest

import rosgraph
import rospy
import rostest
from bim_map_server.srv import SwitchStorey
from graph_localizer.msg import LocalizationStatus
from nav_msgs.msg import OccupancyGrid
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

PKG = "gmcl_handoff"
NODES = ["/localization_manager", "/map_server", "/gmcl", "/graph_localizer"]


def node_count(pbstream):
    """Trajectory nodes of a pbstream, as ogm2pgbm's pbstream_info reports them."""
    out = subprocess.run(["rosrun", "ogm2pgbm", "pbstream_info", pbstream], check=True, stdout=subprocess.PIPE,
                         text=True).stdout
    return int(re.search(r"^\s*nodes\s+(\d+)", out, re.M).group(1))


class StoreysTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("system_storeys_test")
        workspace = rospy.get_param("~workspace")
        cls.work = tempfile.mkdtemp(prefix="system_storeys_")
        subprocess.run([os.path.join(workspace, "scripts", "build_maps.sh"), "--ifc", rospy.get_param("~ifc"),
                        "--out", cls.work, "--no-preview"], check=True, stdout=subprocess.DEVNULL)
        cls.folder = os.path.join(cls.work, "AC20-FZK-Haus")
        cls.index = os.path.join(cls.folder, "AC20-FZK-Haus.storeys.yaml")
        cls.latest = {}
        for topic, kind in (("/storey", String), ("/map", OccupancyGrid), ("/graph_localizer/status", LocalizationStatus),
                            ("/graph_localizer/frozen_map", MarkerArray), ("/gmcl/status", LocalizationStatus)):
            rospy.Subscriber(topic, kind, lambda m, t=topic: cls.latest.__setitem__(t, m), queue_size=10)
        cls.log = open(os.path.join(cls.work, "localization.log"), "w")
        cls.launch = subprocess.Popen(["roslaunch", os.path.join(workspace, "launch", "localization.launch"),
                                       "storeys:=" + cls.index, "output:=screen"],
                                      stdout=cls.log, stderr=subprocess.STDOUT, start_new_session=True)
        try:
            rospy.wait_for_service("/switch_storey", timeout=60)
        except BaseException:
            cls.tearDownClass()
            raise
        cls.switch = rospy.ServiceProxy("/switch_storey", SwitchStorey)

    @classmethod
    def tearDownClass(cls):
        if cls.launch.poll() is None:
            os.killpg(cls.launch.pid, signal.SIGINT)
            try:
                cls.launch.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(cls.launch.pid, signal.SIGKILL)
                cls.launch.wait()
        cls.log.close()
        shutil.rmtree(cls.work, ignore_errors=True)

    def wait_for(self, what, predicate, timeout=30.0):
        deadline = time.time() + timeout
        while time.time() < deadline:
            if predicate():
                return
            time.sleep(0.1)
        self.fail("timed out waiting for %s; last messages: %s" % (
            what, {k: getattr(v, "message", getattr(v, "data", type(v).__name__)) for k, v in self.latest.items()}))

    def frozen_nodes(self):
        m = self.latest.get("/graph_localizer/frozen_map")
        return None if m is None else sum(len(x.points) for x in m.markers if x.ns == "frozen_nodes")

    def status_says(self, text):
        s = self.latest.get("/graph_localizer/status")
        return s is not None and text in s.message

    def alive(self):
        master = rosgraph.Master("/system_storeys_test")
        up = []
        for n in NODES:
            try:
                master.lookupNode(n)
                up.append(n)
            except Exception:
                pass
        return up

    def test_one_call_switches_all_and_a_missing_pbstream_is_reported(self):
        ground = os.path.join(self.folder, "AC20-FZK-Haus_Erdgeschoss.pbstream")
        attic = os.path.join(self.folder, "AC20-FZK-Haus_Dachgeschoss.pbstream")
        # Start: the storey at elevation 0, its pose-graph map, waiting for GMCL's hand-off.
        self.wait_for("the ground floor", lambda: self.latest.get("/storey") is not None
                      and self.latest["/storey"].data == "Erdgeschoss" and self.frozen_nodes() == node_count(ground)
                      and self.status_says("storey Erdgeschoss"))
        self.assertEqual(self.latest["/graph_localizer/status"].state, LocalizationStatus.IDLE)
        ground_map = self.latest["/map"]
        # GMCL (a nodelet: it subscribes as its manager) takes /map from the map server.
        self.assertIn("/localization_manager", self.map_subscribers())

        # One call: the map server serves the attic, the graph localizer loads the attic's pbstream.
        res = self.switch("Dachgeschoss")
        self.assertTrue(res.success, res.message)
        self.assertEqual(res.storey, "Dachgeschoss")
        self.wait_for("the attic", lambda: self.latest["/storey"].data == "Dachgeschoss"
                      and self.frozen_nodes() == node_count(attic) and self.status_says("storey Dachgeschoss"))
        self.assertNotEqual(self.latest["/map"].data, ground_map.data, "/map did not change with the storey")
        status = self.latest["/graph_localizer/status"]
        self.assertEqual(status.state, LocalizationStatus.IDLE)
        self.assertFalse(status.publishing_tf)
        self.assertIn("waiting for a hand-off", status.message)

        # Back to a storey whose pose-graph map is gone: reported with the file, no map, nothing dies.
        os.rename(ground, ground + ".moved")
        self.assertTrue(self.switch("Erdgeschoss").success)
        self.wait_for("the missing pbstream report", lambda: self.status_says("no map")
                      and self.status_says("AC20-FZK-Haus_Erdgeschoss.pbstream"))
        self.assertEqual(self.latest["/storey"].data, "Erdgeschoss")
        time.sleep(1.0)
        self.assertEqual(self.alive(), NODES)
        self.assertIsNone(self.launch.poll(), "roslaunch exited")

    def map_subscribers(self):
        _, subs, _ = rosgraph.Master("/system_storeys_test").getSystemState()
        return [n for t, ns in subs if t == "/map" for n in ns]


if __name__ == "__main__":
    rostest.rosrun(PKG, "system_storeys", StoreysTest, sys.argv)
