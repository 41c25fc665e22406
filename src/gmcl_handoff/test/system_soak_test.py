#!/usr/bin/python3
"""A short soak of the whole system (system_soak.py on this rostest's master): a few simulated minutes played
fast through launch/localization.launch. Asserts that the nodelet manager's memory is flat after warm-up
(least-squares slope), the pose error stays bounded and does not grow from window to window, the CPU per scan
does not grow, every scan is localized (the play rate is real-time safe) and no node died. The hour-long run is
scripts/soak.sh."""
import os
import sys
import tempfile
import unittest

import rospy
import rostest

import system_common
import system_soak

PKG = "gmcl_handoff"


class SoakTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("system_soak_test")
        g = rospy.get_param
        cls.work = tempfile.mkdtemp(prefix="system_soak_")
        cls.args = system_soak.parse_args([
            "--workspace", g("~workspace"), "--ifc", g("~ifc"), "--scenario", g("~scenario", "S1-2"),
            "--minutes", str(g("~minutes", 5.0)), "--rate", str(g("~rate", 4.0)), "--out", cls.work,
            "--warmup-min", str(g("~warmup_min", 2.0)), "--window-min", str(g("~window_min", 1.0)),
            "--table-min", str(g("~table_min", 1.0)), "--max-slope", str(g("~max_slope", 60.0)),
            "--max-error", str(g("~max_error", 0.1)), "--use-master"])
        try:
            cls.out = system_soak.Soak(cls.args).run()
        except BaseException:
            system_common.remove_work(cls.work, "soak test")
            raise
        cls.bad = system_soak.check(cls.out, cls.args)

    @classmethod
    def tearDownClass(cls):
        system_common.remove_work(cls.work, "soak test")

    def test_memory_flat_after_warmup(self):
        self.assertNotIn("memory", self.bad, self.bad.get("memory"))

    def test_error_bounded_and_not_growing(self):
        self.assertNotIn("error", self.bad, self.bad.get("error"))

    def test_cpu_per_scan_stable(self):
        self.assertNotIn("cpu", self.bad, self.bad.get("cpu"))

    def test_every_scan_localized(self):
        self.assertNotIn("scans", self.bad, self.bad.get("scans"))

    def test_no_node_died(self):
        self.assertNotIn("nodes", self.bad, self.bad.get("nodes"))


if __name__ == "__main__":
    rostest.rosrun(PKG, "system_soak", SoakTest, sys.argv)
