#!/usr/bin/python3
"""rviz with launch/localization.rviz on a bench bag, through launch/bag_playback.launch, under Xvfb.

Makes a short bench run (bench/run) and its pose-graph map, starts its own X server (Xvfb), runs
bag_playback.launch with rviz:=true and record:=true on this rostest's master, takes screenshots of the
screen while GMCL localizes and at the end (ImageMagick's import), keeps them as test artifacts and checks
that they show the map (free and occupied cells) and the scan, and that the recording holds the poses.
"""
import os
import shutil
import subprocess
import sys
import tempfile
import time
import unittest

import rosbag
import rospy
import rostest
from graph_localizer.msg import LocalizationStatus
from system_common import bench_run, stop_group

PKG = "gmcl_handoff"
SCAN_RGB = (0, 170, 255)   # the Scan display's flat colour in localization.rviz
BACKGROUND = (48, 48, 48)


def read_ppm(path):
    """(width, height, bytes) of a binary PPM (P6, maxval 255)."""
    with open(path, "rb") as f:
        data = f.read()
    fields, pos = [], 0
    while len(fields) < 4:
        while data[pos:pos + 1].isspace():
            pos += 1
        if data[pos:pos + 1] == b"#":
            pos = data.index(b"\n", pos) + 1
            continue
        end = pos
        while not data[end:end + 1].isspace():
            end += 1
        fields.append(data[pos:end])
        pos = end
    if fields[0] != b"P6" or int(fields[3]) != 255:
        raise ValueError("%s: not an 8-bit binary PPM" % path)
    w, h = int(fields[1]), int(fields[2])
    return w, h, data[pos + 1:pos + 1 + 3 * w * h]


def pixel_classes(ppm):
    """Counts of the pixels that are: the scan's colour, free map cells (light grey), occupied cells (black),
    the background."""
    w, h, px = read_ppm(ppm)
    counts = {"scan": 0, "free": 0, "occupied": 0, "background": 0, "total": w * h}
    for i in range(0, len(px), 3):
        r, g, b = px[i], px[i + 1], px[i + 2]
        if abs(r - SCAN_RGB[0]) < 40 and abs(g - SCAN_RGB[1]) < 40 and abs(b - SCAN_RGB[2]) < 40:
            counts["scan"] += 1
        elif r > 200 and g > 200 and b > 200 and max(r, g, b) - min(r, g, b) < 20:
            counts["free"] += 1
        elif r < 25 and g < 25 and b < 25:
            counts["occupied"] += 1
        elif (r, g, b) == BACKGROUND:
            counts["background"] += 1
    return counts


class RvizTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("system_rviz_test")
        cls.work, cls.launch, cls.xvfb, cls.xvfb_pipe = None, None, None, None
        try:
            cls.run_rviz()
        except BaseException:
            cls.stop()
            if cls.work:
                shutil.rmtree(cls.work, ignore_errors=True)
            raise

    @classmethod
    def stop(cls):
        stop_group(cls.launch)
        if cls.xvfb is not None and cls.xvfb.poll() is None:
            cls.xvfb.terminate()
            cls.xvfb.wait(timeout=10)
        if cls.xvfb_pipe is not None:
            os.close(cls.xvfb_pipe)
            cls.xvfb_pipe = None

    @classmethod
    def run_rviz(cls):
        workspace = rospy.get_param("~workspace")
        cls.artifacts = rospy.get_param("~artifacts")
        os.makedirs(cls.artifacts, exist_ok=True)
        cls.work = tempfile.mkdtemp(prefix="system_rviz_")
        scenario = rospy.get_param("~scenario", "S2-2")
        map_yaml, pbstream, bag = bench_run(workspace, rospy.get_param("~ifc"), scenario,
                                            rospy.get_param("~duration", 30.0), cls.work,
                                            storey=rospy.get_param("~storey", "Erdgeschoss"))
        cls.gmcl_status = []
        rospy.Subscriber("/gmcl/status", LocalizationStatus, cls.gmcl_status.append, queue_size=100)

        # Our own X server; -displayfd tells the display number it picked.
        r, w = os.pipe()
        cls.xvfb_log = open(os.path.join(cls.artifacts, "system_rviz_xvfb.log"), "w")
        cls.xvfb = subprocess.Popen(["Xvfb", "-displayfd", str(w), "-screen", "0", "1280x800x24", "-nolisten", "tcp",
                                     "-noreset"], pass_fds=(w,), stdin=subprocess.DEVNULL, stdout=cls.xvfb_log,
                                    stderr=subprocess.STDOUT, start_new_session=True)
        os.close(w)
        # Read up to the newline and keep the pipe open while Xvfb runs: closing it early makes Xvfb's write
        # fail ("Cannot write display number to fd") and the server exit.
        number = b""
        while not number.endswith(b"\n"):
            chunk = os.read(r, 16)
            if not chunk:
                break
            number += chunk
        number = number.decode().strip()
        cls.xvfb_pipe = r
        if not number.isdigit() or cls.xvfb.poll() is not None:
            raise RuntimeError("Xvfb did not start (see %s)" % cls.xvfb_log.name)
        display = ":" + number
        subprocess.run(["xdpyinfo" if shutil.which("xdpyinfo") else "true", "-display", display], check=True,
                       stdout=subprocess.DEVNULL)
        env = dict(os.environ, DISPLAY=display)
        cls.env = env
        cls.record = os.path.join(cls.work, "output.bag")
        log = open(os.path.join(cls.artifacts, "system_rviz_launch.log"), "w")
        cls.launch = launch = subprocess.Popen(
            ["roslaunch", os.path.join(workspace, "launch", "bag_playback.launch"),
             "bag:=" + bag, "map:=" + map_yaml, "pbstream:=" + pbstream,
             "rviz:=true", "record:=true", "record_bag:=" + cls.record, "delay:=8", "exit_at_end:=true", "seed:=1"],
            env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        # Seconds after the launch (the bag plays from about delay + 2 s on, for its duration): screenshot 1 while
        # GMCL localizes (particles, SER cells), screenshot 2 shortly before the bag ends.
        cls.shots = []
        started = time.time()
        for name, at in (("system_rviz_gmcl.png", rospy.get_param("~shot_1", 16.0)),
                         ("system_rviz_late.png", rospy.get_param("~shot_2", 36.0))):
            deadline = started + at
            while time.time() < deadline and launch.poll() is None:
                time.sleep(0.2)
            path = os.path.join(cls.artifacts, name)
            subprocess.run(["import", "-display", display, "-window", "root", path], check=True)
            ppm = os.path.join(cls.work, name + ".ppm")
            subprocess.run(["/usr/bin/convert", path, ppm], check=True)
            cls.shots.append((path, pixel_classes(ppm)))
            print("[rviz test] %s: %s" % (path, cls.shots[-1][1]), file=sys.stderr)
        try:
            launch.wait(timeout=60)  # exit_at_end: the bag ends, roslaunch stops, the recording is closed
        except subprocess.TimeoutExpired:
            pass
        cls.stop()
        log.close()

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.work, ignore_errors=True)

    def test_screenshots_show_map_and_scan(self):
        for path, c in self.shots:
            self.assertLess(c["background"], 0.9 * c["total"], "%s is (nearly) blank: %s" % (path, c))
            # The FZK-Haus ground floor at 55 px/m: about 200 m2 of free space, walls, a 270 deg scan.
            self.assertGreater(c["free"], 100000, "%s: too few free-space pixels: %s" % (path, c))
            self.assertGreater(c["occupied"], 5000, "%s: too few wall pixels: %s" % (path, c))
            self.assertGreater(c["scan"], 300, "%s: too few scan pixels: %s" % (path, c))

    def test_recording_holds_the_outputs(self):
        self.assertTrue(self.gmcl_status, "GMCL never published a status")
        with rosbag.Bag(self.record) as bag:
            topics = bag.get_type_and_topic_info().topics
        for topic in ("/gmcl_pose", "/gmcl/status", "/graph_localizer/status", "/tf", "/ground_truth", "/odom"):
            self.assertIn(topic, topics, "%s not recorded (got %s)" % (topic, sorted(topics)))
            self.assertGreater(topics[topic].message_count, 0)


if __name__ == "__main__":
    rostest.rosrun(PKG, "system_rviz", RvizTest, sys.argv)
