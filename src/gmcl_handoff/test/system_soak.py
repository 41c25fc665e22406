#!/usr/bin/python3
"""Soak run of the whole system: a long simulated bench run (the bench's route repeats its room loops until the
duration is filled) played fast through launch/localization.launch with sim time, on its own ROS master.

While it plays, the nodelet manager's memory (VmRSS) and CPU time (utime + stime) are sampled from /proc; map ->
odom, both status topics and the graph localizer's processing time are recorded (rosbag record, so the
measurement costs the system nothing). Afterwards it prints the memory curve, the memory slope after warm-up
(least squares), and per window the system's pose error (map -> odom composed with odometry, against
/ground_truth), the manager's CPU per scan, the graph localizer's processing time and the lag of map -> odom
behind the scan (real-time safety of the play rate). The first 30 s play at real time (GMCL's global
localization and the hand-off: the particle spread is too heavy to play fast on 2 cores), the rest at --rate.
--check turns bounds into the exit code.

  scripts/soak.sh [HOURS]                      (the documented command; 1 hour by default)
  system_soak.py --workspace WS --minutes M [--rate R] [--out DIR] [--check --max-slope MB_PER_H --max-error M]
"""
import argparse
import json
import math
import os
import socket
import subprocess
import sys
import time

import rosbag
import rosgraph

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import system_common as sc  # noqa: E402

PAGE = os.sysconf("SC_CLK_TCK")


def proc_sample(pid):
    """(VmRSS [MB], CPU time utime + stime [s], threads) of a process."""
    rss = threads = None
    with open("/proc/%d/status" % pid) as f:
        for line in f:
            if line.startswith("VmRSS:"):
                rss = int(line.split()[1]) / 1024.0
            elif line.startswith("Threads:"):
                threads = int(line.split()[1])
    with open("/proc/%d/stat" % pid) as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return rss, (int(fields[11]) + int(fields[12])) / PAGE, threads


def least_squares(xs, ys):
    """Slope and intercept of the least-squares line."""
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    if sxx == 0:
        return 0.0, my
    slope = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx
    return slope, my - slope * mx


def free_port():
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


def percentile(values, q):
    v = sorted(values)
    return v[min(len(v) - 1, int(q * len(v)))] if v else float("nan")


class Soak:
    def __init__(self, a):
        self.a = a
        self.duration = a.minutes * 60.0
        os.makedirs(a.out, exist_ok=True)
        self.procs = []

    def log(self, text):
        print("[soak] " + text, flush=True)

    # --- The run ---
    def run(self):
        a = self.a
        t = time.monotonic()
        self.map_yaml, self.pbstream, self.bag = sc.bench_run(a.workspace, a.ifc, a.scenario, self.duration,
                                                              os.path.join(a.out, "bench"), seed=a.seed,
                                                              timeout=600 + self.duration)
        self.log("bench run of %.0f s simulated (%s) and its pose-graph map in %.0f s" % (
            self.duration, a.scenario, time.monotonic() - t))
        env = dict(os.environ, ROS_HOME=os.path.join(a.out, "ros_home"), PYTHONUNBUFFERED="1")
        if not a.use_master:  # our own master on a free port
            port = free_port()
            env.update(ROS_MASTER_URI="http://localhost:%d" % port, ROS_HOSTNAME="localhost")
            env.pop("ROS_IP", None)
        os.makedirs(env["ROS_HOME"], exist_ok=True)
        self.env = env
        try:
            if not a.use_master:
                self.procs.append(subprocess.Popen(["roscore", "-p", str(port)], stdout=self.logfile("roscore.log"),
                                                   stderr=subprocess.STDOUT, env=env, start_new_session=True))
            master = rosgraph.Master("/soak", master_uri=env["ROS_MASTER_URI"])
            deadline = time.time() + 30
            while not master.is_online():
                if time.time() > deadline:
                    raise RuntimeError("the ROS master at %s did not start" % env["ROS_MASTER_URI"])
                time.sleep(0.2)
            master.setParam("/use_sim_time", True)
            # This process reads the sim clock for the /proc samples (a tiny message at rosbag play's 100 Hz).
            import rospy
            from rosgraph_msgs.msg import Clock
            if not rospy.core.is_initialized():
                os.environ.update(ROS_MASTER_URI=env["ROS_MASTER_URI"])
                if "ROS_HOSTNAME" in env:
                    os.environ["ROS_HOSTNAME"] = env["ROS_HOSTNAME"]
                rospy.init_node("soak", anonymous=False, disable_signals=True)
            self.clock = None
            self.clock_sub = rospy.Subscriber("/clock", Clock, self.on_clock, queue_size=1)
            return self.play(master)
        finally:
            for p in reversed(self.procs):
                sc.stop_group(p)
            if getattr(self, "clock_sub", None) is not None:
                self.clock_sub.unregister()

    def on_clock(self, msg):
        self.clock = msg.clock.to_sec()

    def logfile(self, name):
        return open(os.path.join(self.a.out, name), "w")

    def play(self, master):
        a = self.a
        launch = sc.start_localization(a.workspace, self.map_yaml, self.pbstream, os.path.join(a.out, "localization.log"),
                                       seed=a.gmcl_seed, env=self.env)
        self.procs.append(launch)
        self.record_bag = os.path.join(a.out, "output.bag")
        self.procs.append(subprocess.Popen(
            ["rosbag", "record", "-O", self.record_bag, "__name:=soak_record", "/tf", "/gmcl/status",
             "/graph_localizer/status", "/graph_localizer/processing_time"],
            stdout=self.logfile("record.log"), stderr=subprocess.STDOUT, env=self.env, start_new_session=True))
        deadline = time.time() + 60
        while not (sc.scan_subscribed(master) and self.recorder_ready(master)):
            if time.time() > deadline or launch.poll() is not None:
                raise RuntimeError("the system did not start (see %s)" % os.path.join(a.out, "localization.log"))
            time.sleep(0.2)
        pid = sc.node_pid(master, sc.MANAGER, "/soak")
        time.sleep(3.0)  # the map server's map reaches GMCL
        start = min(a.start_s, self.duration)
        self.log("playing %s: the first %.0f s at real time (global localization, hand-off), the rest at rate %.1f "
                 "(about %.0f min); sampling the manager (pid %d) every %.1f s" % (
                     self.bag, start, a.rate, (start + (self.duration - start) / a.rate) / 60.0, pid, a.sample))
        self.samples = []  # (sim clock [s], rss [MB], cpu [s], threads, wall [s])
        t_play = time.monotonic()
        # Two playbacks, one after the other: the clock stands still in between. -d 1: subscribers connect to the
        # new publishers before the first message; the second starts 1 ms after the first one's last message.
        for args, rate in ((["-u", str(start)], 1.0), (["-s", str(start + 0.001)], a.rate)):
            if args[0] == "-s" and start >= self.duration:
                break
            play = subprocess.Popen(["rosbag", "play", "--clock", "-q", "-d", "1", "-r", str(rate)] + args + [self.bag],
                                    stdout=self.logfile("play.log"), stderr=subprocess.STDOUT, env=self.env,
                                    start_new_session=True)
            self.procs.append(play)
            while play.poll() is None:
                try:
                    if self.clock is not None:
                        self.samples.append((self.clock,) + proc_sample(pid) + (time.monotonic(),))
                except OSError:
                    raise RuntimeError("the nodelet manager (pid %d) ended during the run" % pid)
                if launch.poll() is not None:
                    raise RuntimeError("roslaunch ended during the run")
                time.sleep(a.sample)
            if play.returncode != 0:
                raise RuntimeError("rosbag play failed (exit %d)" % play.returncode)
        self.wall = time.monotonic() - t_play
        time.sleep(2.0)
        self.alive = [n for n in sc.NODES if sc.node_alive(master, n, "/soak")]
        self.samples.append((self.clock,) + proc_sample(pid) + (time.monotonic(),))
        for p in reversed(self.procs[0 if a.use_master else 1:]):
            sc.stop_group(p)
        return self.analyse()

    @staticmethod
    def recorder_ready(master):
        try:
            _, subs, _ = master.getSystemState()
        except Exception:
            return False
        return any(topic == "/tf" and "/soak_record" in nodes for topic, nodes in subs)

    # --- Analysis ---
    def analyse(self):
        a = self.a
        t = time.monotonic()
        odom, truth, scans = sc.Trajectory(), sc.Trajectory(), []
        with rosbag.Bag(self.bag) as b:
            t0 = b.get_start_time()
            for topic, msg, _ in b.read_messages(topics=["/odom", "/ground_truth"]):
                p = msg.pose.pose if topic == "/odom" else msg.pose
                (odom if topic == "/odom" else truth).add(msg.header.stamp.to_nsec(), p.position.x, p.position.y,
                                                          sc.yaw_of(p.orientation))
            for _, _, stamp in b.read_messages(topics=["/scan"], raw=True):
                scans.append(stamp.to_sec() - t0)
        errors, lags, proc_ms, states = [], [], [], []
        with rosbag.Bag(self.record_bag) as b:
            for topic, msg, rec_t in b.read_messages():
                if topic == "/tf":
                    for x in msg.transforms:
                        if x.header.frame_id.lstrip("/") == "map" and x.child_frame_id.lstrip("/") == "odom":
                            m = (x.header.stamp.to_nsec(), x.transform.translation.x, x.transform.translation.y,
                                 sc.yaw_of(x.transform.rotation))
                            e = sc.system_error(m, odom, truth)
                            st = m[0] * 1e-9 - sc.TRANSFORM_TOLERANCE - t0
                            errors.append((st, None if e is None else e[1]))
                            lags.append((st, rec_t.to_sec() - t0 - st))
                elif topic == "/graph_localizer/processing_time":
                    proc_ms.append((rec_t.to_sec() - t0, msg.data))
                else:
                    states.append((rec_t.to_sec() - t0, topic.split("/")[1], msg.state, msg.publishing_tf))
        self.log("analysis read the bags in %.0f s" % (time.monotonic() - t))
        return self.report(t0, errors, lags, proc_ms, states, scans)

    def report(self, t0, errors, lags, proc_ms, states, scans):
        a = self.a
        dur = self.duration
        samples = [(c - t0, rss, cpu, th, w) for c, rss, cpu, th, w in self.samples if c >= t0]
        out = {"simulated_s": dur, "rate": a.rate, "wall_s": round(self.wall, 1), "scenario": a.scenario}

        print("\nsoak: %.0f min simulated (%s, seed %d) at rate %.1f in %.1f min wall; nodelet manager sampled %d times"
              % (dur / 60, a.scenario, a.seed, a.rate, self.wall / 60, len(samples)))
        # Memory curve.
        step = a.table_min * 60.0
        print("\nmemory of the nodelet manager (map server, GMCL, graph localizer):")
        print("  %8s %10s %9s %14s" % ("sim min", "RSS [MB]", "threads", "CPU [% core]"))
        curve, last = [], None
        k = 0
        while k * step <= dur + 1e-6:
            target = k * step
            near = min(samples, key=lambda s: abs(s[0] - target))
            cpu_pct = None
            if last is not None and near[0] > last[0]:
                cpu_pct = 100.0 * (near[2] - last[2]) / (near[4] - last[4])
            print("  %8.0f %10.1f %9d %14s" % (near[0] / 60, near[1], near[3], "-" if cpu_pct is None else "%.0f" % cpu_pct))
            curve.append({"sim_min": round(near[0] / 60, 2), "rss_mb": round(near[1], 2), "threads": near[3]})
            last = near
            k += 1
        warm = [s for s in samples if s[0] >= a.warmup_min * 60.0]
        slope, _ = least_squares([s[0] / 3600.0 for s in warm], [s[1] for s in warm]) if len(warm) > 2 else (float("nan"), 0)
        peak = max(s[1] for s in samples)
        print("  memory slope after %.0f min of warm-up: %+.2f MB per simulated hour (least squares over %d samples); "
              "peak %.1f MB" % (a.warmup_min, slope, len(warm), peak))
        out.update(memory_curve=curve, memory_slope_mb_per_h=round(slope, 3), peak_rss_mb=round(peak, 1),
                   warmup_min=a.warmup_min)

        # Per window: error, CPU per scan, processing time, lag, publisher.
        win = a.window_min * 60.0
        n_win = max(1, int(math.ceil(dur / win - 1e-9)))
        print("\nper %.0f-minute window (sim time): system pose error (map -> odom o odometry vs /ground_truth), "
              "CPU of the manager per scan, graph localizer processing time, map -> odom lag behind the scan:" % a.window_min)
        print("  %9s %9s %9s %9s %9s %8s %12s %12s %12s %10s" % (
            "window", "RMSE[cm]", "mean[cm]", "p95[cm]", "max[cm]", "scans", "tf/scan", "CPU/scan[ms]", "graph[ms]",
            "lag p99[s]"))
        windows = []
        for i in range(n_win):
            lo, hi = i * win, min(dur, (i + 1) * win)
            es = [e for t, e in errors if lo <= t < hi and e is not None]
            ns = sum(1 for t in scans if lo <= t < hi)
            ntf = sum(1 for t, _ in errors if lo <= t < hi)
            ls = [l for t, l in lags if lo <= t < hi]
            pm = [v for t, v in proc_ms if lo <= t < hi]
            inside = [s for s in samples if lo <= s[0] <= hi]
            cpu_ms = None
            if len(inside) >= 2 and ns:
                # CPU over the samples' span, per scan played in that span.
                span_scans = sum(1 for t in scans if inside[0][0] <= t < inside[-1][0])
                if span_scans:
                    cpu_ms = 1000.0 * (inside[-1][2] - inside[0][2]) / span_scans
            w = {"from_min": lo / 60, "to_min": hi / 60, "estimates": len(es), "scans": ns, "tf_per_scan": ntf / ns if ns else 0,
                 "rmse_cm": 100 * math.sqrt(sum(e * e for e in es) / len(es)) if es else None,
                 "mean_cm": 100 * sum(es) / len(es) if es else None, "p95_cm": 100 * percentile(es, 0.95) if es else None,
                 "max_cm": 100 * max(es) if es else None, "cpu_ms_per_scan": cpu_ms,
                 "graph_ms_mean": sum(pm) / len(pm) if pm else None, "lag_p99_s": percentile(ls, 0.99) if ls else None}
            windows.append(w)
            fmt = lambda v, f="%.2f": "-" if v is None else f % v
            print("  %4.0f-%4.0f %9s %9s %9s %9s %8d %12s %12s %12s %10s" % (
                w["from_min"], w["to_min"], fmt(w["rmse_cm"]), fmt(w["mean_cm"]), fmt(w["p95_cm"]), fmt(w["max_cm"]),
                ns, fmt(w["tf_per_scan"], "%.3f"), fmt(cpu_ms), fmt(w["graph_ms_mean"]), fmt(w["lag_p99_s"], "%.3f")))
        out["windows"] = windows
        # Who published map -> odom: hand-offs and losses over the run.
        lost = sum(1 for i in range(1, len(states)) if states[i][1] == "graph_localizer" and states[i][2] == 3
                   and not any(s[1] == "graph_localizer" and s[2] == 3 for s in states[max(0, i - 1):i]))
        all_es = [e for _, e in errors if e is not None]
        out.update(lost_episodes=lost, nodes_alive=self.alive, estimates=len(all_es),
                   max_error_cm=100 * max(all_es) if all_es else None,
                   rmse_cm=100 * math.sqrt(sum(e * e for e in all_es) / len(all_es)) if all_es else None)
        print("\nwhole run: RMSE %.2f cm, max %.2f cm over %d estimates; graph localizer lost %d times; nodes alive "
              "at the end: %s" % (out["rmse_cm"] or float("nan"), out["max_error_cm"] or float("nan"), len(all_es), lost,
                                  ", ".join(self.alive)))
        with open(os.path.join(a.out, "soak.json"), "w") as f:
            json.dump(out, f, indent=1)
        with open(os.path.join(a.out, "memory.csv"), "w") as f:
            f.write("sim_s,rss_mb,cpu_s,threads\n" + "".join("%.1f,%.2f,%.2f,%d\n" % s[:4] for s in samples))
        print("figures in %s (soak.json, memory.csv)" % a.out)
        return out


def check(out, a):
    """The bounds of --check: {kind: violation} (empty when all hold)."""
    bad = {}
    if not out["memory_slope_mb_per_h"] <= a.max_slope:
        bad["memory"] = "memory slope %.2f MB/h > %.2f" % (out["memory_slope_mb_per_h"], a.max_slope)
    # Full windows only (the last one may hold a few scans).
    ws = [w for w in out["windows"] if w["to_min"] - w["from_min"] >= 0.5 * a.window_min]
    if out["max_error_cm"] is None or out["max_error_cm"] > 100 * a.max_error:
        bad["error"] = "max error %s cm > %.1f" % (out["max_error_cm"], 100 * a.max_error)
    elif any(w["rmse_cm"] is None for w in ws):
        bad["error"] = "windows without estimates"
    elif len(ws) >= 2 and ws[-1]["rmse_cm"] > 1.5 * ws[0]["rmse_cm"] + 1.0:
        bad["error"] = "error grew: RMSE %.2f cm in the last window, %.2f in the first" % (ws[-1]["rmse_cm"], ws[0]["rmse_cm"])
    cpu = [w["cpu_ms_per_scan"] for w in ws if w["cpu_ms_per_scan"] is not None]
    if len(cpu) >= 2 and cpu[-1] > 1.5 * cpu[0]:
        bad["cpu"] = "CPU per scan grew: %.2f ms in the last window, %.2f in the first" % (cpu[-1], cpu[0])
    low = [w for w in ws if w["tf_per_scan"] < 0.99]
    if low:
        bad["scans"] = "map -> odom for %.1f %% of the scans from minute %.0f (scans dropped: rate too high?)" % (
            100 * low[0]["tf_per_scan"], low[0]["from_min"])
    if sorted(out["nodes_alive"]) != sorted(sc.NODES):
        bad["nodes"] = "nodes not alive at the end: %s" % sorted(set(sc.NODES) - set(out["nodes_alive"]))
    return bad


def parse_args(argv=None):
    here = os.path.dirname(os.path.abspath(__file__))
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--workspace", default=os.environ.get("BIM_WORKSPACE", os.path.normpath(os.path.join(here, "..", "..", ".."))))
    p.add_argument("--ifc", help="IFC model (default: the FZK-Haus of ../shared/data)")
    p.add_argument("--scenario", default="S1-2")
    p.add_argument("--minutes", type=float, default=60.0, help="simulated robot time [min] (60)")
    p.add_argument("--rate", type=float, default=4.0, help="rosbag play rate after --start-s (4)")
    p.add_argument("--start-s", type=float, default=30.0,
                   help="sim seconds played at real time first: GMCL's global localization and the hand-off (30)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--gmcl-seed", type=int, default=1)
    p.add_argument("--out", help="output folder (default WORKSPACE/out/soak); the bench run in it is reused")
    p.add_argument("--sample", type=float, default=1.0, help="wall seconds between /proc samples (1)")
    p.add_argument("--table-min", type=float, default=5.0, help="memory table step [sim min] (5)")
    p.add_argument("--window-min", type=float, default=10.0, help="error / CPU window [sim min] (10)")
    p.add_argument("--warmup-min", type=float, default=10.0, help="memory slope from this sim minute on (10)")
    p.add_argument("--check", action="store_true", help="exit 1 when a bound below is violated")
    p.add_argument("--max-slope", type=float, default=10.0, help="--check: memory slope bound [MB per sim hour]")
    p.add_argument("--max-error", type=float, default=0.5, help="--check: pose error bound [m] (0.5)")
    p.add_argument("--use-master", action="store_true", help="use the master of ROS_MASTER_URI (a rostest's)")
    a = p.parse_args(argv)
    a.ifc = a.ifc or os.path.normpath(os.path.join(a.workspace, "..", "shared", "data", "ifc", "AC20-FZK-Haus.ifc"))
    a.out = os.path.abspath(a.out or os.path.join(a.workspace, "out", "soak"))
    return a


def main(argv=None):
    a = parse_args(argv)
    out = Soak(a).run()
    if a.check:
        bad = check(out, a)
        print("soak check: %s" % ("passed" if not bad else "FAILED: " + "; ".join(bad.values())))
        return 1 if bad else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
