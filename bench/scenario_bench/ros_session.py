"""One localizer run against a bag: a private ROS master, the method's launch file, `rosbag record` of its
estimate and `rosbag play --clock` of the sequence, all with sim time and their own ROS_HOME. Every process
is started in its own process group and stopped by that id (SIGINT, then SIGTERM, then SIGKILL)."""
from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import threading
import time
from dataclasses import dataclass

import rosgraph

from .methods import Method


@dataclass
class SessionResult:
    ok: bool
    reason: str          # why it failed ("" when ok)
    estimate_bag: str
    wall_s: float
    play_s: float        # wall time of the playback


_ports_lock = threading.Lock()
_ports_given: set[int] = set()


def free_port() -> int:
    """A free TCP port for a ROS master, never the same twice in this process (parallel runs)."""
    with _ports_lock:
        while True:
            with socket.socket() as s:
                s.bind(("localhost", 0))
                port = s.getsockname()[1]
            if port not in _ports_given:
                _ports_given.add(port)
                return port


class Process:
    """A child process in its own process group, logging to a file."""

    def __init__(self, cmd: list[str], log_path: str, env: dict, cwd: str | None = None):
        self.cmd = cmd
        self.log_path = log_path
        self._log = open(log_path, "w")
        self.p = subprocess.Popen(cmd, stdout=self._log, stderr=subprocess.STDOUT, env=env, cwd=cwd,
                                  start_new_session=True)

    def alive(self) -> bool:
        return self.p.poll() is None

    def wait(self, timeout: float) -> bool:
        try:
            self.p.wait(timeout=timeout)
            return True
        except subprocess.TimeoutExpired:
            return False

    def _group_alive(self) -> bool:
        try:
            os.killpg(self.p.pid, 0)
            return True
        except (ProcessLookupError, PermissionError):
            return False

    def _wait_group(self, timeout: float) -> bool:
        """Waits for the leader and every other member of the group (rosbag record's writer, roslaunch's
        nodes) to exit."""
        deadline = time.monotonic() + timeout
        self.wait(timeout)
        while self._group_alive():
            self.p.poll()
            if time.monotonic() > deadline:
                return False
            time.sleep(0.05)
        return True

    def stop(self, timeout: float = 10.0) -> None:
        """SIGINT to the group, then SIGTERM, then SIGKILL, each after waiting for the whole group."""
        for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
            self.p.poll()
            if not self._group_alive():
                break
            try:
                os.killpg(self.p.pid, sig)
            except ProcessLookupError:
                break
            if self._wait_group(wait):
                break
        self.p.poll()
        if not self._log.closed:
            self._log.close()

    def log_text(self) -> str:
        if not self._log.closed:
            self._log.flush()
        try:
            with open(self.log_path, errors="replace") as f:
                return f.read()
        except OSError:
            return ""


def _subscribers(master: rosgraph.Master, topic: str) -> list[str]:
    try:
        _, subs, _ = master.getSystemState()
    except Exception:
        return []
    for name, nodes in subs:
        if name == topic:
            return list(nodes)
    return []


def _died(log: str) -> str | None:
    """The first sign in roslaunch's output that a node ended (crashed, or exited while it should run)."""
    for pattern in (r"REQUIRED process \[[^\]]+\] has died!?", r"\[[^\]]+\] process has died[^\n]*",
                    r"\[[^\]]+\] process has finished cleanly"):
        m = re.search(pattern, log)
        if m:
            return m.group(0).strip()[:200]
    m = re.search(r"(RLException|ResourceNotFound|Invalid roslaunch XML|error loading).*", log)
    return m.group(0).strip()[:200] if m else None


def run_session(method: Method, launch_cmd: list[str], sequence_bag: str, duration: float, work_dir: str,
                rate: float = 1.0, package_path: list[str] = (), log=print) -> SessionResult:
    os.makedirs(work_dir, exist_ok=True)
    t0 = time.monotonic()
    port = free_port()
    uri = f"http://localhost:{port}"
    env = dict(os.environ)
    env["ROS_MASTER_URI"] = uri
    env["ROS_HOME"] = os.path.join(work_dir, "ros_home")
    env["ROS_LOG_DIR"] = os.path.join(work_dir, "ros_home", "log")
    env.pop("ROS_IP", None)
    env["PYTHONUNBUFFERED"] = "1"  # roslaunch's "process has died" must reach its log as it happens
    env["ROS_HOSTNAME"] = "localhost"
    if package_path:
        env["ROS_PACKAGE_PATH"] = os.pathsep.join(list(package_path) + [env.get("ROS_PACKAGE_PATH", "")]).rstrip(os.pathsep)
    os.makedirs(env["ROS_LOG_DIR"], exist_ok=True)
    est_bag = os.path.join(work_dir, "estimate.bag")
    if os.path.exists(est_bag):
        os.remove(est_bag)
    procs: list[Process] = []

    def fail(reason: str) -> SessionResult:
        for p in reversed(procs):
            p.stop()
        return SessionResult(False, reason, est_bag, time.monotonic() - t0, 0.0)

    master = Process(["roscore", "-p", str(port)], os.path.join(work_dir, "roscore.log"), env)
    procs.append(master)
    m = rosgraph.Master("/bench", master_uri=uri)
    deadline = time.monotonic() + 30
    while not m.is_online():
        if not master.alive() or time.monotonic() > deadline:
            return fail(f"the ROS master on port {port} did not start: {master.log_text()[-300:]}")
        time.sleep(0.2)
    m.setParam("/use_sim_time", True)

    topics = [method.estimate_topic] if method.estimate_topic else ["/tf"]
    record = Process(["rosbag", "record", "-O", est_bag, "__name:=bench_record"] + topics,
                     os.path.join(work_dir, "record.log"), env)
    procs.append(record)
    launch = Process(launch_cmd, os.path.join(work_dir, "launch.log"), env)
    procs.append(launch)

    # Play only once the localizer listens (and the recorder is subscribed).
    deadline = time.monotonic() + method.startup_timeout
    while True:
        subs = _subscribers(m, method.ready_topic)
        rec = all("/bench_record" in _subscribers(m, t) for t in topics)
        if any(s != "/bench_record" for s in subs) and rec:
            break
        if not launch.alive():
            return fail(f"roslaunch exited before the localizer subscribed to {method.ready_topic}: "
                        f"{_died(launch.log_text()) or launch.log_text()[-300:].strip()}")
        died = _died(launch.log_text())
        if died:
            return fail(f"node died during start-up: {died}")
        if time.monotonic() > deadline:
            return fail(f"no node subscribed to {method.ready_topic} within {method.startup_timeout:.0f} s")
        time.sleep(0.2)

    t_play = time.monotonic()
    # -d 1: a second after advertising, so subscribers are connected before the first message goes out.
    play = Process(["rosbag", "play", "--clock", "-d", "1", "-r", repr(rate), "--quiet", sequence_bag, "--topics"]
                   + method.play_topics, os.path.join(work_dir, "play.log"), env)
    procs.append(play)
    limit = duration / rate + 60.0
    reason = ""
    while play.alive():
        if time.monotonic() - t_play > limit:
            reason = f"rosbag play did not finish within {limit:.0f} s"
            break
        died = _died(launch.log_text())
        if died:
            reason = f"node died: {died}"
            break
        if not launch.alive():
            died = _died(launch.log_text())
            reason = f"node died: {died}" if died else \
                f"roslaunch exited during playback (exit code {launch.p.returncode})"
            break
        time.sleep(0.25)
    play_s = time.monotonic() - t_play
    if not reason and play.p.returncode not in (0, None):
        reason = f"rosbag play failed (exit code {play.p.returncode}): {play.log_text()[-300:].strip()}"
    time.sleep(1.5)  # the last estimates
    procs.remove(play)
    play.stop()
    record.stop(timeout=20.0)
    procs.remove(record)
    if not reason:
        died = _died(launch.log_text())
        if died:
            reason = f"node died: {died}"
    for p in reversed(procs):
        p.stop()
    if not reason and not os.path.isfile(est_bag):
        reason = f"rosbag record wrote no bag: {record.log_text()[-300:].strip()}"
    return SessionResult(not reason, reason, est_bag, time.monotonic() - t0, play_s)
