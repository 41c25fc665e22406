"""Walking people: discs that walk from room to room at walking speed, pause, and walk on. They keep out of
the robot's way: a person about to step close to the robot waits, and one the robot comes at steps aside."""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage

from .gridplan import GridPlanner, PlanningError
from .rooms import Room
from .route import Route


@dataclass
class PeopleConfig:
    count: int = 0                    # 0 = one per 35 m² of floor, at least 2
    radius: float = 0.25              # m
    speed: tuple[float, float] = (1.0, 1.4)  # m/s, drawn per walk
    pause: tuple[float, float] = (0.5, 4.0)  # s at each destination
    keep_away: float = 0.85           # m between a person's centre and the robot's they try to keep
    rate: float = 20.0                # Hz of the written tracks


def default_count(rooms: list[Room]) -> int:
    return max(2, int(round(sum(r.area for r in rooms) / 35.0)))


def walk_people(blocked: np.ndarray, grid, rooms: list[Room], route: Route, cfg: PeopleConfig,
                rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Tracks of all people over the route's duration: arrays t, id, x, y, radius (one row per sample)."""
    planner = GridPlanner(blocked, grid.resolution, grid.origin, clearance=cfg.radius + 0.05, preferred=0.5,
                          weight=1.0)
    # Where people go and pause: off the robot's route (at least 0.8 m), so that nobody waits in a pocket
    # the robot drives into; they still cross the route on the way.
    on_route = np.zeros(planner.feasible.shape, np.uint8)
    rr = ((route.y - planner.origin[1]) // planner.resolution).astype(int)
    cc = ((route.x - planner.origin[0]) // planner.resolution).astype(int)
    ok = (rr >= 0) & (rr < on_route.shape[0]) & (cc >= 0) & (cc < on_route.shape[1])
    on_route[rr[ok], cc[ok]] = 1
    away = cv2.distanceTransform(1 - on_route, cv2.DIST_L2, 5) * planner.resolution >= 0.8
    # People start and go only where they can walk to the others: furniture and clutter may leave pockets of
    # free floor no person fits into or out of, and someone placed in one would never move.
    labels, count = ndimage.label(planner.feasible, structure=np.ones((3, 3)))
    walkable = planner.feasible
    if count > 1:
        sizes = ndimage.sum_labels(planner.feasible, labels, np.arange(1, count + 1))
        walkable = labels == 1 + int(np.argmax(sizes))
    masks = []
    for r in rooms:
        m = _coarse(r.mask, planner) & walkable
        if (m & away).sum() >= 10:
            m = m & away
        if m.any():
            masks.append(np.argwhere(m))
    if not masks:
        raise PlanningError("no room has space for people")
    n = cfg.count or default_count(rooms)
    dt = 1.0 / cfg.rate
    times = np.arange(route.t[0], route.t[-1] + 0.5 * dt, dt)
    robot = np.array([route.pose_at(t)[:2] for t in times])
    rows = []
    for pid in range(n):
        rows.append(_walk(pid, planner, masks, times, robot, cfg, rng))
    t = np.concatenate([r[0] for r in rows])
    return {"t": t, "id": np.concatenate([np.full(len(r[0]), i) for i, r in enumerate(rows)]),
            "x": np.concatenate([r[1] for r in rows]), "y": np.concatenate([r[2] for r in rows]),
            "radius": np.full(len(t), cfg.radius)}


def _coarse(mask, planner):
    h, w = planner.feasible.shape
    k = max(1, int(round(planner.resolution / planner.fine_resolution)))
    return mask[:h * k, :w * k].reshape(h, k, w, k).mean(axis=(1, 3)) > 0.5


def _random_cell(masks, rng, avoid=None, exclude_room=None):
    rooms = [i for i in range(len(masks)) if i != exclude_room] or list(range(len(masks)))
    i = rooms[int(rng.integers(len(rooms)))]
    cells = masks[i]
    return tuple(int(v) for v in cells[int(rng.integers(len(cells)))]), i


def _walk(pid, planner: GridPlanner, masks, times, robot, cfg: PeopleConfig, rng):
    dt = times[1] - times[0]
    # Start somewhere away from the robot.
    for _ in range(50):
        cell, room = _random_cell(masks, rng)
        pos = np.array(planner.center(*cell))
        if np.hypot(*(pos - robot[0])) > 1.5:
            break
    path, k, speed = None, 0, 0.0
    pause = float(rng.uniform(*cfg.pause))
    xs, ys = np.empty(len(times)), np.empty(len(times))
    horizon = int(3.0 / dt) + 1
    for i in range(len(times)):
        future = robot[i:i + horizon]
        if np.min(np.hypot(future[:, 0] - pos[0], future[:, 1] - pos[1])) < cfg.keep_away:
            # The robot is coming within the next 3 s: step out of its way.
            step = _dodge(planner, pos, future, cfg, dt)
            if step is not None:
                pos = step
                path = None  # replan from here once out of the way
        elif pause > 0:
            pause -= dt
        else:
            if path is None:
                goal, room = _random_cell(masks, rng, exclude_room=room)
                try:
                    start = planner.nearest_feasible(pos[0], pos[1])
                    dist, pred = planner.shortest_paths([start])
                    path = _smooth(_resample(planner.path(pred[0], start, goal), 0.05))
                except PlanningError:
                    path = None
                    pause = 1.0
                k = 0
                speed = float(rng.uniform(*cfg.speed))
            if path is not None:
                # Advance along the path unless that brings the person too close to the robot.
                adv = speed * dt / 0.05
                j = min(len(path) - 1, int(round(k + adv)))
                nxt = path[j]
                soon = robot[i + 1:i + 1 + int(3.0 / dt)]
                if len(soon) == 0 or np.min(np.hypot(soon[:, 0] - nxt[0], soon[:, 1] - nxt[1])) >= cfg.keep_away:
                    pos, k = nxt, k + adv
                if j >= len(path) - 1:
                    path = None
                    pause = float(rng.uniform(*cfg.pause))
        xs[i], ys[i] = pos
    return times, xs, ys


def _dodge(planner: GridPlanner, pos, robot_future, cfg: PeopleConfig, dt):
    """One step (up to 2 m/s, or standing still) to where the robot's next seconds pass farthest."""
    best, best_score = None, -1.0
    for speed in (0.0, 1.0, 2.0):
        for a in (np.linspace(0, 2 * math.pi, 24, endpoint=False) if speed else [0.0]):
            q = pos + speed * dt * np.array([math.cos(a), math.sin(a)])
            if planner.clearance_at(q[0:1], q[1:2])[0] < cfg.radius + 0.02:
                continue
            score = float(np.min(np.hypot(robot_future[:, 0] - q[0], robot_future[:, 1] - q[1])))
            if score > best_score + 1e-9:
                best, best_score = q, score
    return best


def _resample(points: np.ndarray, spacing: float) -> np.ndarray:
    seg = np.hypot(*np.diff(points, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0:
        return points[:1]
    q = np.arange(0.0, s[-1] + 1e-9, spacing)
    if q[-1] < s[-1]:
        q = np.append(q, s[-1])
    return np.stack([np.interp(q, s, points[:, 0]), np.interp(q, s, points[:, 1])], axis=1)


def _smooth(points: np.ndarray, window: int = 9) -> np.ndarray:
    """Moving average over about 0.45 m (end points kept): people do not walk the grid's 45-degree steps."""
    if len(points) <= window:
        return points
    k = np.ones(window) / window
    out = points.copy()
    h = window // 2
    for d in range(2):
        out[h:-h, d] = np.convolve(points[:, d], k, mode="valid")
    return out


def write_csv(people: dict[str, np.ndarray], path: str) -> None:
    order = np.lexsort((people["t"], people["id"]))
    with open(path, "w") as f:
        f.write("t,id,x,y,radius\n")
        for i in order:
            f.write("%.3f,%d,%.4f,%.4f,%.3f\n" % (people["t"][i], people["id"][i], people["x"][i], people["y"][i],
                                                   people["radius"][i]))


def closest_approach(people: dict[str, np.ndarray], route: Route) -> float:
    """The smallest distance between a person's centre and the robot's over the run [m]."""
    best = math.inf
    for t, x, y in zip(people["t"], people["x"], people["y"]):
        rx, ry, _ = route.pose_at(t)
        best = min(best, math.hypot(x - rx, y - ry))
    return best
