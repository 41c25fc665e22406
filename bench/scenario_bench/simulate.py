"""Runs ogm2pgbm's simulate_run (the C++ robot-run simulator) on a world, a route and people."""
from __future__ import annotations

import json
import subprocess
import time
from dataclasses import dataclass

from .ros_tools import find_executable


class SimulationError(Exception):
    pass


@dataclass
class SimOptions:
    seed: int = 1
    noise_free: bool = False
    sensor: str = "ust10lx"                 # simulate_run's sensor preset: ust10lx (realistic) | ideal
    range_noise: float = 0.02               # m
    odom_alpha: tuple = (0.03, 0.0006, 0.02, 0.002)
    laser_x: float = 0.2                    # m ahead of base_link
    laser_z: float = 0.3                    # m above base_link (3D worlds cast there)
    floor_z: float = 0.0                    # m: the storey's floor (3D worlds)
    kidnap_at: float = -1.0                 # s; < 0 = none
    kidnap_skip: float = 0.0                # s
    threads: int = 1
    extra: tuple = ()                       # further simulate_run options (sensor effects), as given

    def args(self) -> list[str]:
        a = ["--seed", str(self.seed), "--sensor", self.sensor, "--range-noise", repr(self.range_noise),
             "--odom-alpha", ",".join(repr(v) for v in self.odom_alpha), "--laser-x", repr(self.laser_x),
             "--laser-z", repr(self.laser_z), "--floor-z", repr(self.floor_z), "--threads", str(self.threads),
             *self.extra]
        if self.noise_free:
            a.append("--noise-free")
        if self.kidnap_at >= 0:
            a += ["--kidnap-at", repr(self.kidnap_at), "--kidnap-skip", repr(self.kidnap_skip)]
        return a


def simulate_run(world_yaml: str, trajectory_csv: str, out_bag: str, options: SimOptions,
                 people_csv: str | None = None, timeout: float = 600.0, world_mesh: str | None = None) -> dict:
    """Writes the bag; returns simulate_run's JSON summary (plus the wall time of the call). With `world_mesh`
    the laser sees the 3D mesh and `world_yaml` is only the drivable map the poses are checked against. A
    simulation that takes longer than `timeout` s (normally it runs tens of times faster than real time) is
    an error."""
    cmd = [find_executable("ogm2pgbm", "simulate_run"), "--world", world_yaml, "--trajectory", trajectory_csv,
           "--out", out_bag, "--quiet"] + options.args()
    if world_mesh:
        cmd += ["--world-mesh", world_mesh]
    if people_csv:
        cmd += ["--people", people_csv]
    t0 = time.monotonic()
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        raise SimulationError(f"simulate_run did not finish within {timeout:.0f} s: {' '.join(cmd)}") from None
    if r.returncode != 0:
        raise SimulationError(r.stderr.strip() or f"simulate_run failed with exit code {r.returncode}")
    try:
        summary = json.loads(r.stdout.strip().splitlines()[-1])
    except (IndexError, json.JSONDecodeError):
        raise SimulationError(f"simulate_run printed no summary: {r.stdout!r}") from None
    summary["call_wall_s"] = time.monotonic() - t0
    return summary
