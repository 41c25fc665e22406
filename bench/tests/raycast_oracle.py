"""An independent ray caster for the tests (numpy, all beams at once): exact grid traversal through a
map_server grid, then discs. What the simulator's scans are checked against."""
from __future__ import annotations

import math

import numpy as np

from scenario_bench.grid import FREE, OCCUPIED


def cast_scan(grid, x, y, yaw, angles, range_min, range_max, discs=()):
    """LaserScan ranges (+inf = no return) of beams at `angles` (relative to yaw) from (x, y)."""
    res = grid.resolution
    a = yaw + np.asarray(angles, float)
    dx, dy = np.cos(a), np.sin(a)
    gx, gy = (x - grid.origin[0]) / res, (y - grid.origin[1]) / res
    n = len(a)
    cx0, cy0 = math.floor(gx), math.floor(gy)
    h, w = grid.cells.shape
    stop = np.full(n, range_max)       # where the beam stopped [m]
    hit = np.zeros(n, bool)
    if not (0 <= cx0 < w and 0 <= cy0 < h) or grid.cells[cy0, cx0] != FREE:
        raise ValueError(f"the sensor at ({x}, {y}) is not in a free cell")
    with np.errstate(divide="ignore"):
        tdx = np.where(dx != 0, np.abs(1.0 / dx), np.inf)
        tdy = np.where(dy != 0, np.abs(1.0 / dy), np.inf)
    tmx = np.where(dx != 0, np.where(dx > 0, cx0 + 1 - gx, gx - cx0) * tdx, np.inf)
    tmy = np.where(dy != 0, np.where(dy > 0, cy0 + 1 - gy, gy - cy0) * tdy, np.inf)
    sx, sy = np.where(dx > 0, 1, -1), np.where(dy > 0, 1, -1)
    cx, cy = np.full(n, cx0), np.full(n, cy0)
    max_t = range_max / res
    active = np.arange(n)
    while len(active):
        ux = tmx[active] < tmy[active]
        t = np.where(ux, tmx[active], tmy[active])
        tmx[active] = np.where(ux, tmx[active] + tdx[active], tmx[active])
        tmy[active] = np.where(ux, tmy[active], tmy[active] + tdy[active])
        cx[active] += np.where(ux, sx[active], 0)
        cy[active] += np.where(ux, 0, sy[active])
        done = t >= max_t
        c, r = cx[active], cy[active]
        out = (c < 0) | (r < 0) | (c >= w) | (r >= h)
        v = np.full(len(active), FREE)
        inside = ~done & ~out
        v[inside] = grid.cells[r[inside], c[inside]]
        occ = inside & (v == OCCUPIED)
        unk = inside & (v != OCCUPIED) & (v != FREE)
        stopped = out | occ | unk
        stop[active[stopped & ~done]] = t[stopped & ~done] * res
        hit[active[occ]] = True
        active = active[~(done | stopped)]
    for (px, py, pr) in discs:
        ox, oy = x - px, y - py
        c = ox * ox + oy * oy - pr * pr
        if c <= 0:
            continue
        b = ox * dx + oy * dy
        disc = b * b - c
        t = np.where(disc >= 0, -b - np.sqrt(np.maximum(disc, 0)), np.inf)
        closer = (disc >= 0) & (t > 0) & (t < stop)
        stop[closer] = t[closer]
        hit[closer] = True
    return np.where(hit & (stop >= range_min) & (stop <= range_max), stop, np.inf)
