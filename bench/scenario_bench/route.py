"""The robot's route: a tour through every room (through the doors), driven loop after loop until the
sequence is long enough, smoothed, and timed with a velocity profile that respects speed, acceleration and
turn-rate limits. Where the tour doubles back (leaving a room the way it came) the robot stops and turns on
the spot, as a differential-drive robot does."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy.ndimage import maximum_filter1d

from .gridplan import GridPlanner, PlanningError
from .rooms import Room


@dataclass
class RouteConfig:
    duration: float = 150.0       # s of driving
    max_speed: float = 1.0        # m/s cruise (the paper's Summit XL ran at about 1 m/s)
    accel: float = 0.6            # m/s² forward and braking
    lateral_accel: float = 0.8    # m/s² in turns
    max_turn_rate: float = 1.2    # rad/s while driving
    spin_rate: float = 0.8        # rad/s when turning on the spot
    spin_accel: float = 1.5       # rad/s²
    robot_radius: float = 0.25    # m: the route keeps at least radius + margin from every obstacle
    margin: float = 0.1           # m
    goals_per_room: int = 3       # points around each room visited per loop (a loop through it; 1 in corridors)
    cusp_angle: float = 150.0     # deg; sharper reversals become stop-and-turn
    rate: float = 100.0           # Hz of the written trajectory


@dataclass
class Route:
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    rooms_visited: list[str] = field(default_factory=list)
    left_out: list[str] = field(default_factory=list)  # rooms the robot cannot reach from the tour
    loops: int = 0
    length: float = 0.0
    stops: int = 0

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def speeds(self) -> np.ndarray:
        return np.hypot(np.diff(self.x), np.diff(self.y)) / np.diff(self.t)

    def turn_rates(self) -> np.ndarray:
        return np.diff(np.unwrap(self.yaw)) / np.diff(self.t)

    def write_csv(self, path: str) -> None:
        with open(path, "w") as f:
            f.write("t,x,y,yaw\n")
            for row in zip(self.t, self.x, self.y, self.yaw):
                f.write("%.4f,%.5f,%.5f,%.6f\n" % row)

    def pose_at(self, t: float) -> tuple[float, float, float]:
        i = int(np.clip(np.searchsorted(self.t, t), 1, len(self.t) - 1))
        f = (t - self.t[i - 1]) / (self.t[i] - self.t[i - 1])
        f = min(max(f, 0.0), 1.0)
        dyaw = math.remainder(self.yaw[i] - self.yaw[i - 1], 2 * math.pi)
        return (self.x[i - 1] + f * (self.x[i] - self.x[i - 1]), self.y[i - 1] + f * (self.y[i] - self.y[i - 1]),
                math.remainder(self.yaw[i - 1] + f * dyaw, 2 * math.pi))


def _room_goals(planner: GridPlanner, room_mask_coarse: np.ndarray, k: int, rng: np.random.Generator,
                min_clearance: float = 0.45):
    """Points to visit in a room: its most open point for k = 1; otherwise k points around it at angles
    2 pi / k apart, as far out as clearance allows, so that visiting them in turn drives a loop."""
    d = np.where(room_mask_coarse & planner.feasible, planner.dist, 0.0)
    if d.max() <= 0:
        return []
    # The loop's centre: one of the room's most open points (a different one per variant).
    best = np.argwhere(d >= 0.8 * d.max())
    r0, c0 = (int(v) for v in best[int(rng.integers(len(best)))])
    if k == 1:
        return [(r0, c0)]
    ok = d >= max(planner.clearance, min(min_clearance, 0.8 * d.max()))
    rows, cols = np.nonzero(ok)
    if len(rows) == 0:
        return [(r0, c0)]
    theta0 = float(rng.uniform(0, 2 * math.pi))
    cx, cy = planner.center(r0, c0)
    goals = []
    for j in range(k):
        th = theta0 + 2 * math.pi * j / k
        for radius in np.arange(2.0, 0.25, -0.1):
            x, y = cx + radius * math.cos(th), cy + radius * math.sin(th)
            r, c = planner.cell_of(x, y)
            if 0 <= r < d.shape[0] and 0 <= c < d.shape[1] and ok[r, c]:
                goals.append((r, c))
                break
    # Keep goals that are at least 0.6 m apart (a small room may give fewer).
    out = []
    for g in goals:
        if all(math.hypot(g[0] - h[0], g[1] - h[1]) * planner.resolution >= 0.6 for h in out):
            out.append(g)
    return out or [(r0, c0)]


def _coarse_mask(mask: np.ndarray, planner: GridPlanner) -> np.ndarray:
    h, w = planner.feasible.shape
    k = max(1, int(round(planner.resolution / planner.fine_resolution)))
    m = mask[:h * k, :w * k].reshape(h, k, w, k)
    return m.mean(axis=(1, 3)) > 0.5


def _resample(points: np.ndarray, spacing: float) -> np.ndarray:
    seg = np.hypot(*np.diff(points, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0:
        return points[:1]
    n = max(2, int(math.ceil(s[-1] / spacing)) + 1)
    q = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(q, s, points[:, 0]), np.interp(q, s, points[:, 1])], axis=1)


def _smooth(points: np.ndarray, planner: GridPlanner, min_clearance: float, iterations: int = 150) -> np.ndarray:
    """Laplacian smoothing with a pull back to the centred path; a point only moves where it stays clear."""
    if len(points) < 3:
        return points
    orig = points.copy()
    p = points.copy()
    for _ in range(iterations):
        lap = 0.5 * (p[:-2] + p[2:]) - p[1:-1]
        q = p[1:-1] + 0.5 * lap + 0.03 * (orig[1:-1] - p[1:-1])
        ok = planner.clearance_at(q[:, 0], q[:, 1]) >= min_clearance
        p[1:-1][ok] = q[ok]
    return p


def _profile(p: np.ndarray, yaw: np.ndarray, cfg: RouteConfig) -> tuple[np.ndarray, np.ndarray]:
    """Times and speeds at the points of a segment that starts and ends at rest: cruise speed, lateral
    acceleration and turn rate limits from the heading change per metre, then forward (acceleration) and
    backward (braking) passes. Between points the speed changes at constant acceleration."""
    ds = np.maximum(np.hypot(*np.diff(p, axis=0).T), 1e-9)
    kseg = np.abs(np.diff(yaw)) / ds                  # curvature of each piece
    kpt = np.maximum(np.concatenate([[kseg[0]], kseg]), np.concatenate([kseg, [kseg[-1]]]))
    kpt = maximum_filter1d(kpt, size=3)
    v = np.minimum.reduce([np.full(len(p), cfg.max_speed),
                           np.sqrt(cfg.lateral_accel / np.maximum(kpt, 1e-9)),
                           cfg.max_turn_rate / np.maximum(kpt, 1e-9)])
    v[0] = v[-1] = 0.0
    for i in range(1, len(p)):
        v[i] = min(v[i], math.sqrt(v[i - 1] ** 2 + 2 * cfg.accel * ds[i - 1]))
    for i in range(len(p) - 2, -1, -1):
        v[i] = min(v[i], math.sqrt(v[i + 1] ** 2 + 2 * cfg.accel * ds[i]))
    dt = 2 * ds / np.maximum(v[:-1] + v[1:], 1e-6)
    return np.concatenate([[0.0], np.cumsum(dt)]), v


def _spin_time(angle: float, cfg: RouteConfig) -> tuple[float, callable]:
    """A turn on the spot by `angle` rad with a trapezoidal rate profile: (duration, angle(t))."""
    a = abs(angle)
    w, al = cfg.spin_rate, cfg.spin_accel
    if a < 1e-9:
        return 0.0, lambda t: 0.0
    if a < w * w / al:  # triangular
        tr = math.sqrt(a / al)
        total = 2 * tr

        def f(t):
            t = min(max(t, 0.0), total)
            return 0.5 * al * t * t if t < tr else a - 0.5 * al * (total - t) ** 2
    else:
        tr = w / al
        total = 2 * tr + (a - w * tr) / w

        def f(t):
            t = min(max(t, 0.0), total)
            if t < tr:
                return 0.5 * al * t * t
            if t > total - tr:
                return a - 0.5 * al * (total - t) ** 2
            return 0.5 * al * tr * tr + w * (t - tr)
    sign = 1.0 if angle > 0 else -1.0
    return total, lambda t: sign * f(t)


def _heading(p: np.ndarray) -> np.ndarray:
    d = np.gradient(p, axis=0)
    return np.arctan2(d[:, 1], d[:, 0])


def _loop_order(goals, here, d, rng):
    """The goals around a room in angular order, starting at the one nearest to `here`, in a random sense."""
    if len(goals) <= 2:
        return sorted(goals, key=lambda g: d(here, g))
    cr = np.mean([g[0] for g in goals])
    cc = np.mean([g[1] for g in goals])
    ang = sorted(goals, key=lambda g: math.atan2(g[0] - cr, g[1] - cc))
    if rng.random() < 0.5:
        ang.reverse()
    i = min(range(len(ang)), key=lambda j: d(here, ang[j]))
    return ang[i:] + ang[:i]


def plan_route(planner: GridPlanner, rooms: list[Room], cfg: RouteConfig, rng: np.random.Generator,
               start_room: int | None = None, variants: int = 4) -> Route:
    """Plans a tour through all rooms, repeated until `cfg.duration` s of driving. Each loop visits the rooms
    in another order and at other points (one of `variants` goal sets per room)."""
    masks = {r.index: _coarse_mask(r.mask, planner) for r in rooms}
    pools: dict[int, list[list[tuple[int, int]]]] = {}
    for r in rooms:
        k = 1 if r.kind == "corridor" else cfg.goals_per_room + (1 if r.area > 20.0 else 0)
        sets = [g for g in (_room_goals(planner, masks[r.index], k, rng) for _ in range(variants)) if g]
        if sets:
            pools[r.index] = sets
    if not pools:
        raise PlanningError("no room has space for the robot")
    if start_room is None or start_room not in pools:
        # Start in the best-connected room (the corridor of a flat): most other rooms' faces point at it.
        links = {i: 0 for i in pools}
        for r in rooms:
            for f in r.faces:
                if f.neighbour in links:
                    links[f.neighbour] += 1
        start_room = max(links, key=lambda i: (links[i], rooms[i].area))
    # Shortest paths from a goal on demand (a tour of a large storey visits few of its rooms' goals).
    rows: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}

    def row(a):
        if a not in rows:
            dist, pred = planner.shortest_paths([a])
            rows[a] = (dist[0], pred[0])
        return rows[a]

    def d(a, b):
        return row(a)[0][planner.index(b)]
    component = planner.components()

    def reach(i):
        h = component[planner.index(pools[i][0][0])]
        return [j for j in pools if all(component[planner.index(g)] == h for gs in pools[j] for g in gs)]
    # A storey may fall apart into parts the robot cannot drive between (two flats): tour the part with the
    # most floor, starting in its best-connected room.
    parts = {i: reach(i) for i in pools}
    best = max(parts.values(), key=lambda js: sum(rooms[j].area for j in js))
    if start_room not in best:
        start_room = max(best, key=lambda i: (sum(f.neighbour in best for r in rooms for f in r.faces if r.index == i), rooms[i].area))
    left_out = [rooms[i].name for i in pools if i not in best]
    pools = {i: pools[i] for i in best}
    home = pools[start_room][0][0]

    # Loops over all rooms, nearest room next; from the second loop on a random one of the two nearest
    # first, so the loops differ. Loops are added until the path is longer than the robot can drive in the
    # duration at full speed (the timed route is then cut to the duration).
    sequence = [home]
    pts: list = []
    loops = 0

    def extend(a, b):
        seg = planner.path(row(a)[1], a, b)
        pts.extend((seg[1:] if pts else seg).tolist())
        return float(np.sum(np.hypot(*np.diff(seg, axis=0).T))) if len(seg) > 1 else 0.0
    length = 0.0
    while (length < cfg.duration * cfg.max_speed + 1.0 or loops == 0) and loops < 200:
        # A storey of one room (a single-room house, an attic): the tour drives between that room's goals.
        todo = [i for i in pools if i != start_room] or [start_room]
        first = True
        while todo:
            here = sequence[-1]
            todo.sort(key=lambda i: min(d(here, g) for g in pools[i][loops % len(pools[i])]))
            pick = todo.pop(int(rng.integers(min(2, len(todo)))) if (first and loops > 0) else 0)
            first = False
            for g in _loop_order(pools[pick][loops % len(pools[pick])], here, d, rng):
                if g != sequence[-1]:
                    length += extend(sequence[-1], g)
                sequence.append(g)
        if home != sequence[-1]:
            length += extend(sequence[-1], home)
        sequence.append(home)
        loops += 1
    if len(pts) < 2:
        raise PlanningError(f"no room to drive to from {rooms[start_room].name}")
    route = _time_route(np.array(pts), planner, cfg, [])
    route.loops = loops
    route.left_out = left_out
    # The rooms the driven (cut to the duration) route passes through, in the order it enters them.
    c = np.floor((route.x - planner.origin[0]) / planner.fine_resolution).astype(int)
    r = np.floor((route.y - planner.origin[1]) / planner.fine_resolution).astype(int)
    for k in range(len(route.t)):
        for room in rooms:
            if 0 <= r[k] < room.mask.shape[0] and 0 <= c[k] < room.mask.shape[1] and room.mask[r[k], c[k]]:
                if room.name not in route.rooms_visited:
                    route.rooms_visited.append(room.name)
                break
    return route


def _time_route(pts: np.ndarray, planner: GridPlanner, cfg: RouteConfig, visited: list[str]) -> Route:
    # Split where the path doubles back (leaving a room the way it came, a dead end): where the direction
    # over the 0.5 m before a point and the 0.5 m after it differ by more than cusp_angle.
    step = np.hypot(*np.diff(pts, axis=0).T)
    s_arc = np.concatenate([[0.0], np.cumsum(step)])
    back = np.searchsorted(s_arc, s_arc - 0.5, side="left")
    ahead = np.minimum(np.searchsorted(s_arc, s_arc + 0.5, side="left"), len(pts) - 1)
    vin = pts - pts[back]
    vout = pts[ahead] - pts
    nin, nout = np.hypot(*vin.T), np.hypot(*vout.T)
    ok = (nin > 0.2) & (nout > 0.2)
    cosang = np.einsum("ij,ij->i", vin, vout) / np.maximum(nin * nout, 1e-12)
    turn = np.where(ok, np.degrees(np.arccos(np.clip(cosang, -1.0, 1.0))), 0.0)
    cuts = [0]
    for i in np.argsort(-turn):
        if turn[i] <= cfg.cusp_angle:
            break
        if all(abs(s_arc[i] - s_arc[c]) > 0.6 for c in cuts[1:]) and 0.3 < s_arc[i] < s_arc[-1] - 0.3:
            cuts.append(int(i))
    cuts = sorted(cuts) + [len(pts) - 1]
    min_clear = cfg.robot_radius + cfg.margin * 0.5
    T, X, Y, YAW, V = [], [], [], [], []
    t0 = 0.0
    yaw_prev = None
    stops = 0
    for a, b in zip(cuts[:-1], cuts[1:]):
        seg = pts[a:b + 1]
        if len(seg) < 2 or np.hypot(*(seg[-1] - seg[0])) < 1e-9 and len(seg) < 3:
            continue
        seg = _smooth(_resample(seg, 0.1), planner, min_clear)
        seg = _resample(_smooth(_resample(seg, 0.05), planner, min_clear, 60), 0.05)
        if len(seg) < 3:
            continue
        yaw = np.unwrap(_heading(seg))
        ts, vs = _profile(seg, yaw, cfg)
        if yaw_prev is not None:
            turn = math.remainder(yaw[0] - yaw_prev, 2 * math.pi)
            dur, ang = _spin_time(turn, cfg)
            if dur > 0:
                stops += 1
                n = max(2, int(dur * cfg.rate))
                for k in range(1, n + 1):
                    tk = dur * k / n
                    T.append(t0 + tk)
                    X.append(X[-1])
                    Y.append(Y[-1])
                    YAW.append(yaw_prev + ang(tk))
                    V.append(0.0)
                t0 += dur
            yaw = yaw - (yaw[0] - (YAW[-1] if YAW else yaw[0]))  # continue the unwrapped heading
        start = 1 if T else 0
        T.extend((t0 + ts[start:]).tolist())
        X.extend(seg[start:, 0].tolist())
        Y.extend(seg[start:, 1].tolist())
        YAW.extend(yaw[start:].tolist())
        V.extend(vs[start:].tolist())
        t0 = T[-1]
        yaw_prev = YAW[-1]
    T, X, Y, YAW, V = map(np.asarray, (T, X, Y, YAW, V))
    if T[-1] < cfg.duration:
        raise PlanningError(f"the route lasts only {T[-1]:.1f} s < {cfg.duration:.1f} s")
    # Sample at the output rate up to the requested duration; between two points the robot accelerates
    # uniformly from one speed to the next (on the spot the heading follows the spin samples).
    tq = np.arange(0.0, cfg.duration + 0.5 / cfg.rate, 1.0 / cfg.rate)
    i = np.clip(np.searchsorted(T, tq, side="right") - 1, 0, len(T) - 2)
    tau = tq - T[i]
    dt = T[i + 1] - T[i]
    ds = np.hypot(X[i + 1] - X[i], Y[i + 1] - Y[i])
    acc = (V[i + 1] ** 2 - V[i] ** 2) / (2 * np.maximum(ds, 1e-12))
    moving = ds > 1e-9
    f = np.where(moving, (V[i] * tau + 0.5 * acc * tau ** 2) / np.maximum(ds, 1e-12), tau / np.maximum(dt, 1e-12))
    f = np.clip(f, 0.0, 1.0)
    xq = X[i] + f * (X[i + 1] - X[i])
    yq = Y[i] + f * (Y[i + 1] - Y[i])
    yawq = YAW[i] + f * (YAW[i + 1] - YAW[i])
    length = float(np.sum(np.hypot(np.diff(xq), np.diff(yq))))
    return Route(tq, xq, yq, np.remainder(yawq + math.pi, 2 * math.pi) - math.pi, rooms_visited=visited,
                 length=length, stops=stops)


def check_drivable(route: Route, blocked: np.ndarray, grid, robot_radius: float) -> tuple[bool, float, float]:
    """Whether the robot (a disc) stays clear of every blocked cell of `grid`'s raster along the route:
    (ok, smallest clearance [m], time of it)."""
    dist = cv2.distanceTransform((~blocked).astype(np.uint8), cv2.DIST_L2, 5) * grid.resolution
    c, r = grid.to_cell(route.x, route.y)
    c = np.clip(np.floor(c).astype(int), 0, grid.width - 1)
    r = np.clip(np.floor(r).astype(int), 0, grid.height - 1)
    clear = dist[r, c]
    i = int(np.argmin(clear))
    return bool(clear[i] >= robot_radius), float(clear[i]), float(route.t[i])
