"""Shortest paths on a grid that keep clear of obstacles: the planner behind the robot's route and the
walking people. Dijkstra over 8-connected cells whose clearance is at least `clearance`, with a cost that
grows near obstacles so paths run down the middle of corridors and doors."""
from __future__ import annotations

import math

import cv2
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra


class PlanningError(Exception):
    """No path: the message says between what."""


class GridPlanner:
    def __init__(self, blocked: np.ndarray, resolution: float, origin: tuple[float, float], clearance: float,
                 preferred: float = 0.8, weight: float = 4.0, cell: float = 0.05):
        """`blocked`: bool grid (row 0 = lowest y) at `resolution`; planning runs on cells of about `cell` m."""
        k = max(1, int(round(cell / resolution)))
        h, w = blocked.shape[0] // k * k, blocked.shape[1] // k * k
        # Distances on the fine grid, then the smallest per coarse cell: conservative.
        dist_fine = cv2.distanceTransform((~blocked).astype(np.uint8), cv2.DIST_L2, 5) * resolution
        self.dist_fine = dist_fine
        self.fine_resolution = resolution
        dist = dist_fine[:h, :w].reshape(h // k, k, w // k, k).min(axis=(1, 3))
        self.resolution = resolution * k
        self.origin = origin
        self.dist = dist
        self.clearance = clearance
        self.feasible = dist >= clearance
        cost = 1.0 + weight * np.clip((preferred - dist) / preferred, 0.0, 1.0) ** 2
        self._graph = self._build(cost)

    def _build(self, cost: np.ndarray) -> csr_matrix:
        h, w = self.feasible.shape
        idx = np.arange(h * w).reshape(h, w)
        rows, cols, vals = [], [], []
        for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
            step = math.hypot(dr, dc) * self.resolution
            r0, r1 = max(0, -dr), h - max(0, dr)
            c0, c1 = max(0, -dc), w - max(0, dc)
            a = (slice(r0, r1), slice(c0, c1))
            b = (slice(r0 + dr, r1 + dr), slice(c0 + dc, c1 + dc))
            # Clearance is 1-Lipschitz and at least several cells wide, so a diagonal step between two
            # feasible cells never squeezes between blocked ones.
            ok = self.feasible[a] & self.feasible[b]
            wgt = step * 0.5 * (cost[a] + cost[b])
            rows.append(idx[a][ok])
            cols.append(idx[b][ok])
            vals.append(wgt[ok])
        rows, cols, vals = np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)
        n = h * w
        return csr_matrix((np.concatenate([vals, vals]), (np.concatenate([rows, cols]), np.concatenate([cols, rows]))),
                          shape=(n, n))

    # Cells <-> world.
    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        return int((y - self.origin[1]) // self.resolution), int((x - self.origin[0]) // self.resolution)

    def center(self, r: int, c: int) -> tuple[float, float]:
        return self.origin[0] + (c + 0.5) * self.resolution, self.origin[1] + (r + 0.5) * self.resolution

    def clearance_at(self, x, y) -> np.ndarray:
        """Distance to the nearest obstacle [m] at world points (fine grid, nearest cell)."""
        c = np.floor((np.asarray(x) - self.origin[0]) / self.fine_resolution).astype(int)
        r = np.floor((np.asarray(y) - self.origin[1]) / self.fine_resolution).astype(int)
        h, w = self.dist_fine.shape
        inside = (r >= 0) & (r < h) & (c >= 0) & (c < w)
        out = np.zeros(np.shape(c), float)
        out[inside] = self.dist_fine[r[inside], c[inside]]
        return out

    def nearest_feasible(self, x: float, y: float, radius: float = 1.0) -> tuple[int, int]:
        r, c = self.cell_of(x, y)
        h, w = self.feasible.shape
        if 0 <= r < h and 0 <= c < w and self.feasible[r, c]:
            return r, c
        k = int(radius / self.resolution) + 1
        r0, r1, c0, c1 = max(0, r - k), min(h, r + k + 1), max(0, c - k), min(w, c + k + 1)
        rr, cc = np.nonzero(self.feasible[r0:r1, c0:c1])
        if len(rr) == 0:
            raise PlanningError(f"no drivable cell within {radius} m of ({x:.2f}, {y:.2f})")
        i = int(np.argmin((rr + r0 - r) ** 2 + (cc + c0 - c) ** 2))
        return int(rr[i] + r0), int(cc[i] + c0)

    def index(self, rc: tuple[int, int]) -> int:
        return rc[0] * self.feasible.shape[1] + rc[1]

    def from_index(self, i: int) -> tuple[int, int]:
        return divmod(int(i), self.feasible.shape[1])

    def components(self) -> np.ndarray:
        """Per cell index: the connected part of the drivable graph it belongs to (infeasible cells are
        parts of their own)."""
        from scipy.sparse.csgraph import connected_components
        return connected_components(self._graph, directed=False)[1]

    def shortest_paths(self, sources: list[tuple[int, int]]):
        """Distances and predecessors from each source (one row each)."""
        idx = [self.index(s) for s in sources]
        return dijkstra(self._graph, directed=False, indices=idx, return_predecessors=True)

    def path(self, pred_row: np.ndarray, source: tuple[int, int], target: tuple[int, int]) -> np.ndarray:
        """World points of the path source -> target from one predecessor row of shortest_paths()."""
        s, t = self.index(source), self.index(target)
        seq = [t]
        while seq[-1] != s:
            p = pred_row[seq[-1]]
            if p < 0:
                raise PlanningError(f"no drivable path from {self.center(*source)} to {self.center(*target)}")
            seq.append(int(p))
        seq.reverse()
        return np.array([self.center(*self.from_index(i)) for i in seq])
