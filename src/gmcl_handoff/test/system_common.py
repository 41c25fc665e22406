"""Shared set-up of the whole-system tests (system_*_test.py) and the soak run (system_soak.py): a bench run and
its pose-graph map, localization.launch in its own process group, questions to the master and the nodelet
manager, and the system's pose error (tf map -> odom composed with odometry, against /ground_truth)."""
import bisect
import math
import os
import shutil
import signal
import subprocess
import sys
from xmlrpc.client import ServerProxy

NODES = ["/localization_manager", "/map_server", "/gmcl", "/graph_localizer"]
NODELETS = ["/map_server", "/gmcl", "/graph_localizer"]  # in the manager; their loader processes are the nodes
MANAGER = "/localization_manager"
# Both localizers post-date map -> odom by transform_tolerance (0.1 s by default): the scan's time is the stamp
# minus this.
TRANSFORM_TOLERANCE = 0.1


def remove_work(work, label):
    """Deletes a test's work folder, or keeps it and says where when SYSTEM_TEST_KEEP is set."""
    if not work:
        return
    if os.environ.get("SYSTEM_TEST_KEEP"):
        print("[%s] kept %s" % (label, work), file=sys.stderr)
    else:
        shutil.rmtree(work, ignore_errors=True)


def yaw_of(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def run(cmd, what, timeout):
    print("[system test] %s: %s" % (what, " ".join(cmd)), file=sys.stderr)
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=timeout)
    if p.returncode != 0:
        raise RuntimeError("%s failed (exit %d):\n%s" % (what, p.returncode, p.stdout[-3000:]))
    return p.stdout


def design_map(bench_output):
    """The as-designed map the bench made (it prints "as-designed map: PATH (...)")."""
    for line in bench_output.splitlines():
        if "as-designed map: " in line:
            return line.split("as-designed map: ", 1)[1].split(" (", 1)[0]
    raise RuntimeError("bench/run did not name its as-designed map:\n" + bench_output[-2000:])


def bench_run(workspace, ifc, scenario, duration, out, seed=1, storey="Erdgeschoss", kidnap_at=None, timeout=300):
    """A simulated run of `scenario` (bench/run: as-built world, people in -2 sequences, /ground_truth) and the
    pose-graph map of the as-designed map: (map yaml, pbstream, bag). Bags are reused by the bench while their
    inputs are unchanged."""
    cmd = [os.path.join(workspace, "bench", "run"), "--ifc", ifc, "--storey", storey, "--scenarios", scenario,
           "--methods", "odometry", "--runs", "1", "--duration", str(duration), "--seed", str(seed), "--out", out]
    if kidnap_at is not None:
        cmd += ["--kidnap-at", str(kidnap_at)]
    map_yaml = design_map(run(cmd, "bench run", timeout))
    pbstream = map_yaml[:-len(".yaml")] + ".pbstream"
    run(["rosrun", "ogm2pgbm", "ogm2pgbm", map_yaml, "-o", pbstream, "--quiet", "--no-preview"], "ogm2pgbm", 120)
    return map_yaml, pbstream, os.path.join(out, "seq", scenario + ".bag")


def start_localization(workspace, map_yaml, pbstream, log_path, seed=1, extra=(), env=None):
    """roslaunch launch/localization.launch (sim time) in its own process group, output to log_path."""
    log = open(log_path, "w")
    p = subprocess.Popen(["roslaunch", os.path.join(workspace, "launch", "localization.launch"), "map:=" + map_yaml,
                          "pbstream:=" + pbstream, "use_sim_time:=true", "seed:=%d" % seed, "output:=screen"]
                         + list(extra), stdout=log, stderr=subprocess.STDOUT, start_new_session=True, env=env)
    p.log = log
    return p


def stop_group(p, timeout=20):
    """SIGINT to the process group of p (roslaunch and its nodes), SIGKILL if it does not end."""
    if p is None:
        return
    if p.poll() is None:
        try:
            os.killpg(p.pid, signal.SIGINT)
            p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
        except ProcessLookupError:
            pass
    log = getattr(p, "log", None)
    if log is not None and not log.closed:
        log.close()


def scan_subscribed(master, node=MANAGER):
    try:
        _, subs, _ = master.getSystemState()
    except Exception:
        return False
    return any(topic == "/scan" and node in nodes for topic, nodes in subs)


def node_pid(master, name, caller="/system_test"):
    """The pid of a node (None when it does not answer)."""
    try:
        code, _, pid = ServerProxy(master.lookupNode(name)).getPid(caller)
        return pid if code == 1 else None
    except Exception:
        return None


def node_alive(master, name, caller="/system_test"):
    return node_pid(master, name, caller) is not None


def loaded_nodelets(manager=MANAGER, timeout=5.0):
    """The nodelets the manager runs (its `list` service), or None when it does not answer."""
    import rospy
    from nodelet.srv import NodeletList
    try:
        rospy.wait_for_service(manager + "/list", timeout=timeout)
        return sorted(rospy.ServiceProxy(manager + "/list", NodeletList)().nodelets)
    except Exception:
        return None


class Trajectory:
    """Poses (x, y, yaw) by stamp [ns], sorted; linear interpolation between neighbours."""

    def __init__(self, samples=()):
        self.t, self.p = [], []
        for s in sorted(samples):
            self.add(*s)

    def add(self, stamp, x, y, yaw):
        if self.t and stamp <= self.t[-1]:
            if stamp == self.t[-1]:
                return
            i = bisect.bisect_left(self.t, stamp)
            self.t.insert(i, stamp)
            self.p.insert(i, (x, y, yaw))
            return
        self.t.append(stamp)
        self.p.append((x, y, yaw))

    def at(self, stamp, max_gap=0.1e9):
        """The pose at stamp, None outside the samples or across a gap over max_gap ns."""
        i = bisect.bisect_left(self.t, stamp)
        if i < len(self.t) and self.t[i] == stamp:
            return self.p[i]
        if i == 0 or i == len(self.t) or self.t[i] - self.t[i - 1] > max_gap:
            return None
        a, b = self.p[i - 1], self.p[i]
        f = (stamp - self.t[i - 1]) / (self.t[i] - self.t[i - 1])
        dyaw = math.atan2(math.sin(b[2] - a[2]), math.cos(b[2] - a[2]))
        return a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), a[2] + f * dyaw


def compose(a, b):
    """a (+) b of 2D poses (x, y, yaw)."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], a[2] + b[2]


def system_pose(map_odom, odom):
    """The system's estimate of base_link in map at the scan behind one map -> odom message (stamp [ns], x, y,
    yaw): map -> odom composed with odom -> base_link at stamp - transform_tolerance. (scan stamp [ns], pose) or
    None without odometry there."""
    t = map_odom[0] - int(TRANSFORM_TOLERANCE * 1e9)
    o = odom.at(t)
    return None if o is None else (t, compose(map_odom[1:4], o))


def system_error(map_odom, odom, truth):
    """(scan stamp [ns], translational error [m]) of one map -> odom message, None without odometry or truth."""
    sp = system_pose(map_odom, odom)
    if sp is None:
        return None
    g = truth.at(sp[0], max_gap=0.03e9)
    return None if g is None else (sp[0], math.hypot(sp[1][0] - g[0], sp[1][1] - g[1]))
