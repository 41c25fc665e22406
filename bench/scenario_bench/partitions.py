"""Changes to the walls between the design and the as-built world: partitions shifted, added and removed.

Every change works on the faces of the as-designed rooms (rooms.py) and edits the world grid with
rectangles aligned to them, so corners and junctions with other walls stay closed.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from shapely.geometry import Polygon

from .grid import FREE, OCCUPIED, GridMap, rasterize_polygon
from .rooms import OPEN, PARTITION, Face, Room


@dataclass
class WallPair:
    """The two faces of one partition wall: a in room a.room looking at room b.room, and b looking back."""
    a: Face
    b: Face
    has_door: bool  # the wall between the two rooms holds a door (or is split otherwise)

    @property
    def rooms(self) -> tuple[int, int]:
        return self.a.room, self.b.room

    @property
    def thickness(self) -> float:
        return float(np.dot(self.b.p0 - self.a.p0, self.a.normal))

    @property
    def length(self) -> float:
        return min(self.a.length, self.b.length)


def _overlap(f: Face, g: Face) -> tuple[float, float]:
    """The extent of g projected onto f's line, clipped to f: (s0, s1) in m along f."""
    t = f.direction
    s = sorted([float(np.dot(g.p0 - f.p0, t)), float(np.dot(g.p1 - f.p0, t))])
    return max(0.0, s[0]), min(f.length, s[1])


def partition_pairs(rooms: list[Room], min_length: float = 1.0) -> list[WallPair]:
    """Partition walls between two rooms, each with its two facing faces (longest facing run per pair)."""
    pairs = []
    for ra in rooms:
        for rb in rooms:
            if rb.index <= ra.index:
                continue
            fa = [f for f in ra.faces if f.kind == PARTITION and f.neighbour == rb.index]
            fb = [f for f in rb.faces if f.kind == PARTITION and f.neighbour == ra.index]
            best = None
            for a in fa:
                for b in fb:
                    if np.dot(a.normal, b.normal) > -0.95:
                        continue  # not facing each other
                    s0, s1 = _overlap(a, b)
                    if s1 - s0 < min_length:
                        continue
                    if best is None or s1 - s0 > best[0]:
                        best = (s1 - s0, a, b)
            if best is None:
                continue
            _, a, b = best
            # A door (or any other interruption) splits the facing runs of at least one side.
            same_line_a = [f for f in fa if abs(np.dot(f.p0 - a.p0, a.normal)) < 0.1 and np.dot(f.normal, a.normal) > 0.95]
            same_line_b = [f for f in fb if abs(np.dot(f.p0 - b.p0, b.normal)) < 0.1 and np.dot(f.normal, b.normal) > 0.95]
            pairs.append(WallPair(a, b, has_door=len(same_line_a) > 1 or len(same_line_b) > 1))
    return pairs


def open_boundaries(rooms: list[Room], min_length: float = 1.5) -> list[Face]:
    """Boundaries between two rooms without a wall (one open area split into two IfcSpaces), one face each."""
    out = []
    for r in rooms:
        for f in r.faces:
            if f.kind == OPEN and f.neighbour > r.index and f.length >= min_length:
                out.append(f)
    return out


def _rect(face: Face, s0: float, s1: float, o0: float, o1: float) -> Polygon:
    """The rectangle s0..s1 along a face and o0..o1 out of its room (negative = into the room)."""
    t, n = face.direction, face.normal
    return Polygon([face.p0 + s0 * t + o0 * n, face.p0 + s1 * t + o0 * n,
                    face.p0 + s1 * t + o1 * n, face.p0 + s0 * t + o1 * n])


def shift_wall(world: GridMap, pair: WallPair, offset: float) -> dict:
    """Moves the partition by `offset` m from room a towards room b (negative: towards a).

    The mover's own face is cut back into the wall by |offset| (no deeper than the wall minus one cell, so
    the wall never opens) and the other side's face is built out into its room by |offset|."""
    grows, shrinks = (pair.a, pair.b) if offset >= 0 else (pair.b, pair.a)
    d = abs(offset)
    half = world.resolution / 2
    s0, s1 = _overlap(grows, shrinks)
    cut = _rect(grows, s0 - half, s1 + half, 0.0, d)
    cut_mask = rasterize_polygon(world, cut) & (world.cells == OCCUPIED)
    t0, t1 = _overlap(shrinks, grows)
    build = _rect(shrinks, t0 - half, t1 + half, -d, 0.0)
    build_mask = rasterize_polygon(world, build) & (world.cells == FREE)
    world.cells[cut_mask] = FREE
    world.cells[build_mask] = OCCUPIED
    return {"change": "shifted", "rooms": [pair.a.room, pair.b.room], "offset_m": round(float(offset), 4),
            "face_a": [pair.a.p0.tolist(), pair.a.p1.tolist()], "normal_a": pair.a.normal.tolist(),
            "extent": [float(s0), float(s1)], "thickness_m": round(pair.thickness, 3)}


def remove_wall(world: GridMap, pair: WallPair) -> dict:
    """Removes the partition between the two faces over their common extent; junctions stay."""
    s0, s1 = _overlap(pair.a, pair.b)
    thick = pair.thickness + world.resolution
    mask = rasterize_polygon(world, _rect(pair.a, s0, s1, -world.resolution / 2, thick)) & (world.cells == OCCUPIED)
    world.cells[mask] = FREE
    return {"change": "removed", "rooms": [pair.a.room, pair.b.room],
            "face_a": [pair.a.p0.tolist(), pair.a.p1.tolist()], "normal_a": pair.a.normal.tolist(),
            "extent": [float(s0), float(s1)], "thickness_m": round(pair.thickness, 3)}


def _reach(world: GridMap, start: np.ndarray, direction: np.ndarray, limit: float) -> float:
    """How far from `start` along `direction` the first occupied cell is (0 if none within limit: the
    partition then ends where the open boundary ends)."""
    step = world.resolution / 2
    for k in range(int(limit / step) + 1):
        p = start + direction * (k * step)
        if world.value_at(p[0], p[1]) == OCCUPIED:
            return k * step + world.resolution
    return 0.0


def add_partition(world: GridMap, face: Face, rng: np.random.Generator, thickness: float = 0.1,
                  door_width: float = 1.0) -> dict:
    """Builds a partition along an open boundary between two rooms, wall to wall, with a doorway."""
    t = face.direction
    ext0 = _reach(world, face.p0, -t, 0.6)
    ext1 = _reach(world, face.p1, t, 0.6)
    s0, s1 = -ext0, face.length + ext1
    lo, hi = 0.3, face.length - 0.3 - door_width
    door_at = float(rng.uniform(lo, hi)) if hi > lo else max(0.0, (face.length - door_width) / 2)
    for a, b in ((s0, door_at), (door_at + door_width, s1)):
        if b - a <= 0:
            continue
        mask = rasterize_polygon(world, _rect(face, a, b, -thickness / 2, thickness / 2)) & (world.cells == FREE)
        world.cells[mask] = OCCUPIED
    return {"change": "added", "rooms": [face.room, face.neighbour], "face": [face.p0.tolist(), face.p1.tolist()],
            "normal": face.normal.tolist(), "thickness_m": thickness,
            "doorway": [door_at, door_at + door_width], "span": [float(s0), float(s1)]}
