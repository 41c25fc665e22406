#!/usr/bin/python3
"""rviz with launch/localization.rviz on a bench bag, through launch/bag_playback.launch, under Xvfb.

Makes a short bench run (bench/run) and its pose-graph map, starts its own X server (Xvfb), runs
bag_playback.launch with rviz:=true and record:=true on this rostest's master, takes screenshots of the
screen while GMCL localizes and at the end (ImageMagick's import), keeps them as test artifacts and checks
that they show the map (free and occupied cells) and the scan on top of it, the status text legible on its
plate, the SER cells while GMCL localizes and none once it is dormant; that rviz loaded the localization panel
and display (pluginlib found graph_localizer's plugins); and that the recording holds the poses.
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
from rosgraph_msgs.msg import Log
from std_srvs.srv import SetBool
from visualization_msgs.msg import Marker
from system_common import bench_run, stop_group

PKG = "gmcl_handoff"
SCAN_RGB = (255, 0, 255)   # the Scan display's flat colour in localization.rviz
BACKGROUND = (48, 48, 48)
PLATE_RGB = (24, 26, 30)   # the status text's plate (graph_localizer/Localization display, opaque)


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


def near(p, q, tolerance):
    return all(abs(a - b) <= tolerance for a, b in zip(p, q))


def luminance(rgb):
    """WCAG 2 relative luminance of an sRGB colour."""
    def linear(c):
        c /= 255.0
        return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4
    r, g, b = (linear(c) for c in rgb)
    return 0.2126 * r + 0.7152 * g + 0.0722 * b


def contrast(a, b):
    """WCAG 2 contrast ratio of two colours (1 .. 21; 4.5 is legible body text)."""
    la, lb = sorted((luminance(a), luminance(b)), reverse=True)
    return (la + 0.05) / (lb + 0.05)


def ser_tint(rgb):
    """A light orange tint as GMCL's see-through SER cells give the white map: red highest, then green, then blue,
    in equal steps (anti-aliased red particles fall off in green much faster than in blue)."""
    r, g, b = rgb
    return r >= 230 and 12 <= r - g <= 60 and abs((r - g) - (g - b)) <= 12


def pixel_classes(ppm):
    """What a screenshot shows, by colour: counts of the scan's pixels, free map cells (light grey), occupied
    cells (black), the background, the status plate; the scan pixels inside the map's extent in the 3D view;
    the status text pixels on the plate and how many of them contrast with the plate beside them; the colours
    of the SER-like tints (a histogram, for comparing screenshots)."""
    w, h, px = read_ppm(ppm)
    counts = {"scan": 0, "free": 0, "occupied": 0, "background": 0, "plate": 0, "total": w * h}
    cls = bytearray(w * h)  # 1 scan, 2 free, 3 occupied, 5 plate, 6 background
    tints = {}
    for i in range(w * h):
        rgb = (px[3 * i], px[3 * i + 1], px[3 * i + 2])
        if near(rgb, SCAN_RGB, 40):
            counts["scan"] += 1
            cls[i] = 1
        elif min(rgb) > 200 and max(rgb) - min(rgb) < 20:
            counts["free"] += 1
            cls[i] = 2
        elif near(rgb, PLATE_RGB, 2):
            counts["plate"] += 1
            cls[i] = 5
        elif max(rgb) < 25:
            counts["occupied"] += 1
            cls[i] = 3
        elif rgb == BACKGROUND:
            counts["background"] += 1
            cls[i] = 6
        elif ser_tint(rgb):
            tints[rgb] = tints.get(rgb, 0) + 1
    counts["tints"] = tints

    def box_of(indices):
        xs, ys = [i % w for i in indices], [i // w for i in indices]
        return (min(xs), min(ys), max(xs), max(ys)) if indices else None

    def inside(i, box):
        return box[0] <= i % w <= box[2] and box[1] <= i // w <= box[3]

    # The 3D view is where rviz's background colour is; the map is the free space drawn in it (the panels' white
    # widgets lie outside). The scan on top of the map: its pixels inside the map's extent.
    # (Columns and rows holding many background pixels: a few stray ones of that grey are in the widgets.)
    cols, rows = [0] * w, [0] * h
    for i in range(w * h):
        if cls[i] == 6:
            cols[i % w] += 1
            rows[i // w] += 1
    xs, ys = [x for x in range(w) if cols[x] >= 100], [y for y in range(h) if rows[y] >= 20]
    view = (min(xs), min(ys), max(xs), max(ys)) if xs and ys else None
    counts["view_box"] = view
    box = counts["plate_box"] = box_of([i for i in range(w * h) if cls[i] == 5])
    counts["map_box"] = box_of([i for i in range(w * h) if cls[i] in (2, 3) and inside(i, view)
                                and not (box and inside(i, box))]) if view else None
    counts["scan_on_map"] = (sum(1 for i in range(w * h) if cls[i] == 1 and inside(i, counts["map_box"]))
                             if counts["map_box"] else 0)

    # The status text: bright pixels inside the bounding box of the plate's pixels, each compared with the
    # plate pixels around it (its surrounding, 7 x 7).
    counts["text"], counts["text_legible"], counts["plate_fill"] = 0, 0, 0.0
    if box:
        counts["plate_fill"] = counts["plate"] / float((box[2] - box[0] + 1) * (box[3] - box[1] + 1))
        for y in range(box[1], box[3] + 1):
            for x in range(box[0], box[2] + 1):
                i = y * w + x
                rgb = (px[3 * i], px[3 * i + 1], px[3 * i + 2])
                if min(rgb) < 170:
                    continue
                counts["text"] += 1
                around = [(px[3 * j], px[3 * j + 1], px[3 * j + 2])
                          for yy in range(max(0, y - 3), min(h, y + 4)) for xx in range(max(0, x - 3), min(w, x + 4))
                          for j in (yy * w + xx,) if cls[j] == 5]
                if around and contrast(rgb, around[len(around) // 2]) >= 4.5:
                    counts["text_legible"] += 1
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
        cls.gmcl_status = []  # (wall time received, message)
        rospy.Subscriber("/gmcl/status", LocalizationStatus, lambda m: cls.gmcl_status.append((time.time(), m)),
                         queue_size=100)
        cls.ser_markers = []  # wall time of each SER marker with cells
        rospy.Subscriber("/ser_cells", Marker,
                         lambda m: cls.ser_markers.append(time.time()) if m.action == Marker.ADD and m.points else None,
                         queue_size=10)
        cls.rviz_log = []
        rospy.Subscriber("/rosout", Log, lambda m: cls.rviz_log.append(m) if m.name == "/rviz" else None,
                         queue_size=1000)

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
        # Screenshot 1 while GMCL localizes: GMCL converges within 2 s of the bag, so the playback is paused at its
        # first SER marker (sim time stands still, nothing changes) for rviz to draw it. Screenshot 2 shortly before
        # the bag ends (seconds after the launch; the bag plays from about delay + 2 s on, for its duration).
        cls.shots = []
        started = time.time()
        while not cls.ser_markers and time.time() < started + 40.0 and launch.poll() is None:
            time.sleep(0.02)
        paused = False
        if cls.ser_markers:
            rospy.wait_for_service("/player/pause_playback", timeout=10.0)
            paused = rospy.ServiceProxy("/player/pause_playback", SetBool)(True).success
        time.sleep(3.0)
        cls.screenshot(display, "system_rviz_gmcl.png")
        if paused:
            rospy.ServiceProxy("/player/pause_playback", SetBool)(False)
        deadline = started + rospy.get_param("~shot_2", 36.0)
        while time.time() < deadline and launch.poll() is None:
            time.sleep(0.2)
        cls.screenshot(display, "system_rviz_late.png")
        try:
            launch.wait(timeout=60)  # exit_at_end: the bag ends, roslaunch stops, the recording is closed
        except subprocess.TimeoutExpired:
            pass
        cls.stop()
        log.close()

    @classmethod
    def screenshot(cls, display, name):
        path = os.path.join(cls.artifacts, name)
        gmcl = cls.gmcl_state_before(time.time())
        subprocess.run(["import", "-display", display, "-window", "root", path], check=True)
        ppm = os.path.join(cls.work, name + ".ppm")
        subprocess.run(["/usr/bin/convert", path, ppm], check=True)
        cls.shots.append((path, pixel_classes(ppm), gmcl))
        summary = {k: v for k, v in cls.shots[-1][1].items() if k != "tints"}
        print("[rviz test] %s: %s, GMCL %s" % (path, summary, gmcl), file=sys.stderr)

    @classmethod
    def gmcl_state_before(cls, now, settle=2.0):
        """GMCL's state at `now` if it has held for `settle` s (rviz has drawn it by then), else None."""
        if not cls.gmcl_status:
            return None
        state, since = cls.gmcl_status[-1][1].state, cls.gmcl_status[-1][0]
        for received, msg in reversed(cls.gmcl_status):
            if msg.state != state:
                break
            since = received
        return state if now - since >= settle else None

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.work, ignore_errors=True)

    def test_screenshots_show_map_and_scan(self):
        for path, c, _ in self.shots:
            self.assertLess(c["background"], 0.9 * c["total"], "%s is (nearly) blank: %s" % (path, c))
            # The FZK-Haus ground floor at 55 px/m: about 200 m2 of free space, walls, a 270 deg scan.
            self.assertGreater(c["free"], 100000, "%s: too few free-space pixels: %s" % (path, c))
            self.assertGreater(c["occupied"], 5000, "%s: too few wall pixels: %s" % (path, c))
            self.assertGreater(c["scan"], 300, "%s: too few scan pixels: %s" % (path, c))

    def test_scan_is_drawn_on_top_of_the_map(self):
        # Visible (test_screenshots_show_map_and_scan) where the map is, also in the first screenshot where
        # particles and SER cells cover the rooms: drawn above them.
        for path, c, _ in self.shots:
            self.assertIsNotNone(c["map_box"], "%s: no map in the 3D view: %s" % (path, c))
            # (Most of it: while GMCL is still unsure, its pose can put some of the scan beyond the outer walls.)
            self.assertGreater(c["scan_on_map"], 0.8 * c["scan"], "%s: the scan is not over the map: %s" % (path, c))

    def test_status_text_is_legible_on_its_plate(self):
        for path, c, _ in self.shots:
            self.assertIsNotNone(c["plate_box"], "%s: no status plate drawn: %s" % (path, c))
            box = c["plate_box"]
            # A plate of several lines (at 14 px) whose box is nearly all plate (rounded corners, the text).
            self.assertGreater(box[2] - box[0], 300, "%s: plate too narrow: %s" % (path, c))
            self.assertGreater(box[3] - box[1], 60, "%s: plate too low: %s" % (path, c))
            self.assertGreater(c["plate_fill"], 0.7, "%s: the plate is not one dark box: %s" % (path, c))
            self.assertGreater(c["text"], 1000, "%s: too little text on the plate: %s" % (path, c))
            # WCAG AA (4.5:1) for every bright pixel of the text against the plate beside it.
            self.assertGreater(c["text_legible"], 0.95 * c["text"], "%s: text without contrast: %s" % (path, c))

    def test_ser_cells_only_while_gmcl_localizes(self):
        (path1, c1, gmcl1), (path2, c2, gmcl2) = self.shots
        self.assertIsNotNone(gmcl1, "GMCL's state changed just before %s" % path1)
        self.assertNotEqual(gmcl1, LocalizationStatus.DORMANT, "GMCL was dormant already at %s" % path1)
        # The SER cells' colour over the map: the commonest light orange tint while GMCL localizes.
        self.assertTrue(c1["tints"], "%s: GMCL localizes but no SER cells are seen" % path1)
        ser = max(c1["tints"], key=c1["tints"].get)
        seen = sum(n for rgb, n in c1["tints"].items() if near(rgb, ser, 8))
        self.assertGreater(seen, 2000, "%s: GMCL localizes but few SER pixels (%s): %d" % (path1, ser, seen))
        self.assertEqual(gmcl2, LocalizationStatus.DORMANT, "GMCL not dormant (for 2 s) at %s" % path2)
        left = {rgb: n for rgb, n in c2["tints"].items() if near(rgb, ser, 8)}
        self.assertEqual(left, {}, "%s: SER-coloured pixels %s while GMCL is dormant" % (path2, ser))

    def test_rviz_loaded_the_localization_panel_and_display(self):
        texts = [m.msg for m in self.rviz_log]
        self.assertTrue(any(t.startswith("localization panel: listening") for t in texts),
                        "rviz did not load graph_localizer/LocalizationPanel; rviz said: %s" % texts[-20:])
        self.assertTrue(any(t.startswith("localization display:") for t in texts),
                        "rviz did not load graph_localizer/Localization; rviz said: %s" % texts[-20:])
        failed = [t for t in texts if "graph_localizer/" in t and ("fail" in t.lower() or "error" in t.lower())]
        self.assertEqual(failed, [])

    def test_recording_holds_the_outputs(self):
        self.assertTrue(self.gmcl_status, "GMCL never published a status")
        self.assertTrue(any(m.event == "hand-off sent" for _, m in self.gmcl_status), "no hand-off event from GMCL")
        self.assertTrue(any(m.event == "hand-off accepted" for _, m in self.gmcl_status),
                        "no accepted hand-off from GMCL")
        with rosbag.Bag(self.record) as bag:
            topics = bag.get_type_and_topic_info().topics
        for topic in ("/gmcl_pose", "/gmcl/status", "/graph_localizer/status", "/tf", "/ground_truth", "/odom"):
            self.assertIn(topic, topics, "%s not recorded (got %s)" % (topic, sorted(topics)))
            self.assertGreater(topics[topic].message_count, 0)


if __name__ == "__main__":
    rostest.rosrun(PKG, "system_rviz", RvizTest, sys.argv)
