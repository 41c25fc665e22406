"""Rooms and wall faces of the as-designed storey, found in the map with the sidecar's space polygons.

A room is the free space inside one IfcSpace outline. Its boundary, simplified to straight runs, gives the
faces the scenario generator works with: along each run we look outwards through the map and classify what
is behind the room's edge: a wall to the outside, a partition wall to another room (with its thickness), an
opening into another room without a wall (two IfcSpaces of one open area), or a door.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
from shapely.geometry import LineString

from .grid import FREE, OCCUPIED, GridMap, rasterize_polygon
from .storey import Storey

# What lies behind a face.
EXTERIOR = "exterior"      # wall, then the outside (unknown)
PARTITION = "partition"    # wall, then another room
OPEN = "open"              # no wall: the next room starts here
DOOR = "door"              # a door's footprint
OTHER = "other"            # anything else (wall then a passage, short runs)

MAX_WALL = 0.8  # m; thicker than that counts as exterior


@dataclass
class Face:
    """A straight run of a room's boundary at the surface of what is behind it."""
    room: int
    kind: str
    neighbour: int        # the room behind a partition or opening, else -1
    p0: np.ndarray        # world [m], on the wall surface
    p1: np.ndarray
    normal: np.ndarray    # unit, pointing out of the room
    thickness: float = 0.0  # m of wall behind the face (partitions)

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.p1 - self.p0))

    @property
    def direction(self) -> np.ndarray:
        return (self.p1 - self.p0) / max(self.length, 1e-12)

    def point(self, s: float, offset: float = 0.0) -> np.ndarray:
        """The point s m along the face and `offset` m into the room."""
        return self.p0 + s * self.direction - offset * self.normal

    def line(self) -> LineString:
        return LineString([self.p0, self.p1])


@dataclass
class Room:
    index: int
    name: str
    mask: np.ndarray  # bool, on the grid the rooms were found on
    area: float       # m² of free space
    faces: list[Face] = field(default_factory=list)

    @property
    def kind(self) -> str:
        return room_kind(self.name)


def room_kind(name: str) -> str:
    """The kind of room a space's name suggests (German and English names), for furnishing it."""
    n = name.lower()
    table = [("bath", ("bad", "bath", "wc", "toilet", "dusche", "shower")),
             ("bedroom", ("schlaf", "bed", "kind", "child")),
             ("kitchen", ("küche", "kueche", "kuche", "kitchen")),
             ("living", ("wohn", "living", "lounge", "ess", "dining")),
             ("corridor", ("flur", "corridor", "hall", "gang", "diele", "lobby", "entrance", "stair", "treppe")),
             ("office", ("büro", "buero", "buro", "office", "arbeit", "study", "meeting", "conference"))]
    for kind, keys in table:
        if any(k in n for k in keys):
            return kind
    return "office"


def find_rooms(storey: Storey, grid: GridMap) -> list[Room]:
    """Rooms on `grid` (the as-designed map, possibly resampled finer) from the storey's spaces.

    Each free cell belongs to at most one room (smaller spaces first: a space nested in a larger one wins)."""
    free = grid.free()
    owner = np.full(grid.cells.shape, -1, np.int32)
    order = sorted(range(len(storey.spaces)), key=lambda i: storey.spaces[i].polygon.area)
    for i in order:
        mask = rasterize_polygon(grid, storey.spaces[i].polygon.buffer(grid.resolution)) & free & (owner < 0)
        owner[mask] = i
    rooms = []
    for i, space in enumerate(storey.spaces):
        mask = owner == i
        # Keep the largest connected part: slivers through door openings are not the room.
        n, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=4)
        if n <= 1:
            continue
        best = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
        mask = labels == best
        area = float(mask.sum()) * grid.resolution ** 2
        if area < 1.0:
            continue
        rooms.append(Room(len(rooms), space.label, mask, area))
    owner_of_room = np.full(grid.cells.shape, -1, np.int32)
    for r in rooms:
        owner_of_room[r.mask] = r.index
    door_mask = np.zeros(grid.cells.shape, bool)
    for d in storey.doors:
        door_mask |= rasterize_polygon(grid, d.polygon.buffer(0.05))
    for r in rooms:
        r.faces = _faces(r, grid, owner_of_room, door_mask)
    return rooms


def _classify(grid: GridMap, owner: np.ndarray, door: np.ndarray, room: int, p, n) -> tuple[str, int, float]:
    """Marches from a boundary point p (cell units) along the outward normal n; returns (kind, neighbour,
    wall thickness in m)."""
    step = 0.5
    max_steps = int(MAX_WALL / grid.resolution / step) + 4
    thickness = 0
    in_wall = False
    for k in range(1, max_steps):
        q = p + n * (k * step)
        c, r = int(np.floor(q[0])), int(np.floor(q[1]))
        if not (0 <= r < grid.height and 0 <= c < grid.width):
            return EXTERIOR, -1, thickness * step * grid.resolution
        if door[r, c]:
            return DOOR, -1, 0.0
        o = owner[r, c]
        if o == room and not in_wall:
            continue
        v = grid.cells[r, c]
        if v == OCCUPIED:
            in_wall = True
            thickness += 1
            continue
        t = thickness * step * grid.resolution
        if v == FREE:
            if o >= 0 and o != room:
                return (PARTITION if in_wall else OPEN), int(o), t
            return OTHER, -1, t
        return (EXTERIOR if in_wall else OTHER), -1, t
    return EXTERIOR, -1, thickness * step * grid.resolution


def _faces(room: Room, grid: GridMap, owner: np.ndarray, door: np.ndarray) -> list[Face]:
    contours, _ = cv2.findContours(room.mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    faces: list[Face] = []
    res = grid.resolution
    for contour in contours:
        poly = cv2.approxPolyDP(contour, 1.5, True)[:, 0, :].astype(float)  # (col, row) of boundary cells
        if len(poly) < 3:
            continue
        # Contour points are cell indices; their centres are at +0.5.
        poly = poly + 0.5
        for a, b in zip(poly, np.roll(poly, -1, axis=0)):
            seg = b - a
            length = np.linalg.norm(seg)
            if length < 2:
                continue
            t = seg / length
            n = np.array([t[1], -t[0]])
            mid = (a + b) / 2
            mc, mr = int(np.floor(mid[0] + 2 * n[0])), int(np.floor(mid[1] + 2 * n[1]))
            if 0 <= mr < grid.height and 0 <= mc < grid.width and room.mask[mr, mc]:
                n = -n  # that way is inside
            samples = np.arange(0.5, length, 1.0)
            kinds = [_classify(grid, owner, door, room.index, a + s * t, n) for s in samples]
            # Runs of equal (kind, neighbour).
            start = 0
            for i in range(1, len(kinds) + 1):
                if i < len(kinds) and kinds[i][:2] == kinds[start][:2]:
                    continue
                s0, s1 = samples[start] - 0.5, samples[i - 1] + 0.5
                kind, nb = kinds[start][:2]
                if (s1 - s0) * res >= 0.2:
                    th = float(np.median([k[2] for k in kinds[start:i]]))
                    # The face lies half a cell out from the boundary cells' centres: on the wall surface.
                    p0 = a + s0 * t + 0.5 * n
                    p1 = a + s1 * t + 0.5 * n
                    to_world = lambda q: np.array([grid.origin[0] + q[0] * res, grid.origin[1] + q[1] * res])
                    faces.append(Face(room.index, kind, nb, to_world(p0), to_world(p1), n.copy(), th))
                start = i
    return faces


def point_in_room(rooms: list[Room], grid: GridMap, x: float, y: float) -> int:
    c, r = grid.to_cell(x, y)
    c, r = int(np.floor(c)), int(np.floor(r))
    if not (0 <= r < grid.height and 0 <= c < grid.width):
        return -1
    for room in rooms:
        if room.mask[r, c]:
            return room.index
    return -1
