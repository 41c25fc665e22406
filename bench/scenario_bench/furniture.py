"""Furniture and clutter: a catalogue of real-sized pieces and their placement in rooms.

Every piece has a footprint (what the robot must drive around) and solids: the piece in 3D as vertical
prisms with their real heights (a cabinet's body, a table's legs and top, a desk's side panels, pedestal and
top, a chair's legs, seat and backrest). The 3D world model ray-casts the solids; the raster world model
draws their section at the LiDAR's height (`parts`: at 0.3 m the whole of a cabinet or bed, only the legs of
a table or chair, the side panels and drawer pedestal of a desk). Pieces stand against wall faces
(rooms.py) or free in a room; a placement is kept only if it stays inside its room, off other pieces and
doors, and leaves every room reachable for the robot.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np
from shapely import affinity
from shapely.geometry import Point, Polygon, box
from shapely.ops import unary_union

import shapely

from .grid import FREE, OCCUPIED, GridMap, rasterize_polygon, rasterize_window
from .rooms import Face, Room


@dataclass
class Solid:
    """A vertical prism: a footprint polygon from z0 to z1 m above the floor."""
    polygon: Polygon
    z0: float
    z1: float


def section(solids: list[Solid], height: float) -> list[Polygon]:
    """The solids' polygons the horizontal plane at `height` cuts."""
    return [s.polygon for s in solids if s.z0 <= height <= s.z1]


@dataclass
class Piece:
    kind: str
    category: str          # "furniture" or "clutter"
    footprint: Polygon     # seen from above
    parts: list            # shapely polygons at LiDAR height (the section of the solids)
    room: int
    occlusion: float       # share of the width that hides the wall behind (for the coverage target)
    wall_length: float = 0.0  # m of wall it stands against (0 = free-standing)
    front: tuple | None = None  # wall pieces: (x, y) of the middle of the front edge and the unit normal into the room
    solids: list = field(default_factory=list)  # Solid: the piece in 3D


def _piece(kind, category, footprint, solids, room, occlusion, wall_length=0.0, front=None) -> Piece:
    """A piece whose parts the Furnisher cuts from its solids at the LiDAR's height when placing it."""
    return Piece(kind, category, footprint, [], room, occlusion, wall_length, front, solids)


# Catalogue: kind -> (widths along the wall [m], depths [m], model, heights [m]). Sizes of common products.
WALL_PIECES = {
    "shelf": ((0.8, 1.0), (0.3, 0.4), "solid", (1.8, 2.0)),
    "cabinet": ((0.6, 0.8, 1.2), (0.45, 0.6), "solid", (0.75, 1.2, 2.0)),
    "filing_cabinet": ((0.45,), (0.6,), "solid", (0.72,)),
    "sideboard": ((1.2, 1.6, 1.8), (0.45,), "solid", (0.8,)),
    "wardrobe": ((1.0, 1.5, 2.0), (0.6,), "solid", (2.0, 2.2)),
    "desk": ((1.4, 1.6), (0.7, 0.8), "desk", (0.74,)),
    "bed": ((1.4, 1.6, 0.9), (2.0,), "solid", (0.45, 0.5)),
    "nightstand": ((0.45,), (0.4,), "solid", (0.55,)),
    "dresser": ((1.0, 1.2), (0.5,), "solid", (0.9,)),
    "sofa": ((1.8, 2.2), (0.9,), "solid", (0.85,)),
    "tv_board": ((1.6, 1.8), (0.4,), "solid", (0.5,)),
    "counter": ((1.2, 1.8, 2.4), (0.6,), "solid", (0.9,)),
    "fridge": ((0.6,), (0.65,), "solid", (1.8,)),
    "bathtub": ((1.7,), (0.75,), "solid", (0.6,)),
    "washbasin": ((0.6, 0.9), (0.45,), "basin", (0.85,)),
    "toilet": ((0.38,), (0.6,), "solid", (0.4,)),
    "shoe_cabinet": ((0.8, 1.2), (0.3,), "solid", (1.0,)),
}

# What a room of each kind gets first (if it fits), before the rest of its plan fills the walls.
ESSENTIALS = {
    "office": ("desk", "shelf"), "bath": ("bathtub", "washbasin", "toilet"), "bedroom": ("bed", "wardrobe"),
    "kitchen": ("counter", "fridge"), "living": ("sofa", "sideboard"), "corridor": (),
}

# Per kind of room: wall pieces with weights, free-standing groups.
ROOM_PLANS = {
    "office": ({"desk": 3, "shelf": 3, "cabinet": 2, "filing_cabinet": 1, "sideboard": 1}, ("office_chair", "plant")),
    "bath": ({"bathtub": 1, "washbasin": 2, "toilet": 1, "cabinet": 2, "shelf": 1}, ()),
    "bedroom": ({"bed": 1, "wardrobe": 3, "nightstand": 2, "dresser": 1, "desk": 1, "shelf": 1}, ("plant",)),
    "kitchen": ({"counter": 4, "fridge": 1, "shelf": 1, "cabinet": 1}, ("dining_set",)),
    "living": ({"sofa": 2, "sideboard": 2, "shelf": 2, "tv_board": 1, "cabinet": 1}, ("dining_set", "armchair", "plant")),
    "corridor": ({"shoe_cabinet": 3, "shelf": 1}, ()),
}
# How many of a kind one room holds at most (others: as many as the walls take).
MAX_PER_ROOM = {"bed": 1, "bathtub": 1, "toilet": 1, "fridge": 1, "tv_board": 1, "sofa": 1, "washbasin": 2,
                "nightstand": 2, "desk": 2, "dresser": 1, "filing_cabinet": 2, "wardrobe": 3}
CORRIDOR_COVERAGE = 0.5  # share of the room target for corridors: a corridor stays passable


def _rect(x0, y0, x1, y1) -> Polygon:
    return box(min(x0, x1), min(y0, y1), max(x0, x1), max(y0, y1))


def _solids(model: str, w: float, d: float, h: float, rng: np.random.Generator) -> tuple[list[Solid], float]:
    """The piece in 3D in its frame (u along the wall 0..w, v into the room 0..d), and the share of the width
    that hides the wall at LiDAR height."""
    if model == "solid":
        return [Solid(_rect(0, 0, w, d), 0.0, h)], 1.0
    if model == "desk":
        panel, ped, top = 0.03, 0.4, 0.03
        side = rng.integers(2)
        px0 = panel if side == 0 else w - panel - ped
        return [Solid(_rect(0, 0, panel, d), 0.0, h - top), Solid(_rect(w - panel, 0, w, d), 0.0, h - top),
                Solid(_rect(px0, 0.05, px0 + ped, d - 0.05), 0.05, 0.6),  # drawer pedestal on castors
                Solid(_rect(0, 0, w, d), h - top, h)], (ped + 2 * panel) / w
    if model == "basin":
        # A washbasin on the wall, its siphon cover (pedestal) below.
        c = w / 2
        return [Solid(_rect(0, 0, w, d), h - 0.18, h), Solid(_rect(c - 0.1, 0.0, c + 0.1, 0.2), 0.0, h - 0.18)], 0.2 / w
    raise ValueError(model)


def _legs(w: float, d: float, leg: float, inset: float = 0.03) -> list[Polygon]:
    return [_rect(x, y, x + leg, y + leg) for x in (inset, w - inset - leg) for y in (inset, d - inset - leg)]


def _chair(cx: float, cy: float, cw: float, back_side: float) -> list[Solid]:
    """A four-legged chair centred at (cx, cy), its backrest on the side `back_side` (+1 / -1 in y)."""
    x0, y0 = cx - cw / 2, cy - cw / 2
    out = [Solid(affinity.translate(p, x0, y0), 0.0, 0.45) for p in _legs(cw, cw, 0.03)]
    out.append(Solid(_rect(x0, y0, x0 + cw, y0 + cw), 0.43, 0.47))
    yb = y0 + cw - 0.03 if back_side > 0 else y0
    out.append(Solid(_rect(x0, yb, x0 + cw, yb + 0.03), 0.47, 0.9))
    return out


def free_group(kind: str, rng: np.random.Generator, detail: np.random.Generator | None = None) -> tuple[Polygon, list[Solid]]:
    """A free-standing piece or group centred at the origin: (footprint, solids). `detail` draws what only the
    3D world shows (default: rng)."""
    detail = detail or rng
    if kind == "dining_set":
        w, d = (1.6, 0.9) if rng.random() < 0.6 else (1.2, 0.8)
        solids = [Solid(affinity.translate(p, -w / 2, -d / 2), 0.0, 0.72) for p in _legs(w, d, 0.06)]
        solids.append(Solid(_rect(-w / 2, -d / 2, w / 2, d / 2), 0.72, 0.76))
        foot = [_rect(-w / 2, -d / 2, w / 2, d / 2)]
        cw = 0.45
        seats = [(-w / 4, -d / 2 - 0.25, -1), (w / 4, -d / 2 - 0.25, -1), (-w / 4, d / 2 + 0.25, 1), (w / 4, d / 2 + 0.25, 1)]
        for (cx, cy, back) in seats:
            solids += _chair(cx, cy, cw, back)
            foot.append(_rect(cx - cw / 2, cy - cw / 2, cx + cw / 2, cy + cw / 2))
        return unary_union(foot).convex_hull, solids
    if kind == "office_chair":
        # Star base (low), gas column, seat and backrest.
        return Point(0, 0).buffer(0.33, 16), [Solid(Point(0, 0).buffer(0.33, 10), 0.03, 0.1),
                                              Solid(Point(0, 0).buffer(0.04, 8), 0.1, 0.45),
                                              Solid(Point(0, 0).buffer(0.25, 12), 0.45, 0.53),
                                              Solid(_rect(-0.22, 0.2, 0.22, 0.25), 0.55, 1.0)]
    if kind == "armchair":
        return _rect(-0.4, -0.4, 0.4, 0.4), [Solid(_rect(-0.4, -0.4, 0.4, 0.4), 0.0, 0.8)]
    if kind == "plant":
        r = float(rng.uniform(0.15, 0.22))
        pot = Point(0, 0).buffer(r, 16)
        return pot, [Solid(pot, 0.0, 0.45), Solid(Point(0, 0).buffer(1.6 * r, 10), 0.45, float(detail.uniform(1.0, 1.5)))]
    raise ValueError(kind)


def clutter_piece(rng: np.random.Generator, detail: np.random.Generator | None = None) -> tuple[str, Polygon, list[Solid]]:
    """Debris and things left lying around (scenario 3): boxes, toppled shelves, fallen chairs, bags. `detail`
    draws the heights (default: rng)."""
    detail = detail or rng
    k = rng.choice(["box", "box", "box", "toppled_shelf", "fallen_chair", "bag", "rubble"])
    if k == "box":
        w, d = rng.uniform(0.25, 0.6, 2)
        p = _rect(-w / 2, -d / 2, w / 2, d / 2)
        return str(k), p, [Solid(p, 0.0, float(detail.uniform(0.25, 0.6)))]
    if k == "toppled_shelf":
        w, d = rng.uniform(1.2, 1.9), rng.uniform(0.3, 0.4)
        p = _rect(-w / 2, -d / 2, w / 2, d / 2)
        return str(k), p, [Solid(p, 0.0, float(d))]
    if k == "fallen_chair":
        # Lying on its back: the backrest and the seat's edge stand up as two bars.
        p1, p2 = _rect(-0.22, -0.45, 0.22, -0.40), _rect(-0.22, 0.0, 0.22, 0.05)
        return str(k), _rect(-0.25, -0.5, 0.25, 0.45), [Solid(p1, 0.0, 0.45), Solid(p2, 0.0, 0.47)]
    if k == "bag":
        p = Point(0, 0).buffer(rng.uniform(0.15, 0.25), 12)
        return str(k), p, [Solid(p, 0.0, float(detail.uniform(0.3, 0.5)))]
    pts = rng.uniform(-0.4, 0.4, (7, 2))
    p = Polygon(pts).convex_hull
    return "rubble", p, [Solid(p, 0.0, float(detail.uniform(0.25, 0.5)))]


@dataclass
class Furnisher:
    """Places pieces into a world, keeping doors free and every room reachable by the robot."""
    world: GridMap                # the LiDAR's world: parts are drawn into it
    rooms: list[Room]
    keepout: Polygon              # no piece may touch it (door zones, the route corridor)
    anchors: list[tuple[float, float]]  # must stay mutually reachable (interior doors)
    robot_radius: float = 0.25
    clearance_margin: float = 0.05
    blocked: np.ndarray | None = None   # what the robot must drive around; default: all but free cells
    pieces: list[Piece] = field(default_factory=list)
    section_height: float = 0.3         # m: the LiDAR's height, where the parts are cut from the solids
    # Draws for what only the 3D world shows (heights of pieces, a plant's foliage): a stream of their own, so
    # that where pieces stand does not depend on them.
    detail_rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0))

    def __post_init__(self):
        # The robot drives around the world's walls, unknown space and whole footprints (it cannot drive
        # under a table), while the LiDAR sees only the parts.
        if self.blocked is None:
            self.blocked = self.world.cells != FREE
        self.blocked = self.blocked.copy()
        shapely.prepare(self.keepout)
        self._footprints: list[Polygon] = []
        self._buckets: dict[tuple[int, int], list[int]] = {}
        for p in self.pieces:
            self._index(p.footprint)
        # Where the robot's centre can be: farther than its radius and margin from anything blocked. Kept up to
        # date piece by piece (a footprint only takes away the cells within that distance of it).
        dist = cv2.distanceTransform((~self.blocked).astype(np.uint8), cv2.DIST_L2, 5) * self.world.resolution
        self._passable = dist > self.robot_radius + self.clearance_margin
        # The rooms' cells (flat indices, room by room) for their reachable areas.
        cells = [np.flatnonzero(r.mask) for r in self.rooms]
        self._room_cells = np.concatenate(cells) if cells else np.zeros(0, np.int64)
        self._room_starts = np.cumsum([0] + [len(c) for c in cells])
        # Anchors that are connected now must stay connected (a storey may hold separate flats: each keeps
        # its own connections), and every room keeps a reachable share of its floor.
        n, labels = cv2.connectedComponents(self._passable.astype(np.uint8), connectivity=8)
        groups: dict[int, list] = {}
        for a in self.anchors:
            lab = self._label_at(labels, a)
            if lab > 0:
                groups.setdefault(lab, []).append(a)
        self._groups = list(groups.values())
        areas = self._room_areas(labels, n, set(groups) if groups else None)
        self._room_min_area = {r.index: min(2.0, 0.25 * areas[k]) for k, r in enumerate(self.rooms)}

    def _index(self, footprint: Polygon) -> None:
        k = len(self._footprints)
        self._footprints.append(footprint)
        for key in self._bucket_keys(footprint.bounds):
            self._buckets.setdefault(key, []).append(k)

    @staticmethod
    def _bucket_keys(bounds, pad: float = 0.0, size: float = 1.0):
        x0, y0, x1, y1 = bounds
        return [(i, j) for i in range(int(math.floor((x0 - pad) / size)), int(math.floor((x1 + pad) / size)) + 1)
                for j in range(int(math.floor((y0 - pad) / size)), int(math.floor((y1 + pad) / size)) + 1)]

    def _label_at(self, labels: np.ndarray, xy) -> int:
        c, r = self.world.to_cell(xy[0], xy[1])
        c, r = int(c), int(r)
        return int(labels[r, c]) if 0 <= r < self.world.height and 0 <= c < self.world.width else 0

    def _room_areas(self, labels: np.ndarray, n: int, kept: set | None) -> np.ndarray:
        """m² of reachable floor per room (by index; kept: the components that count, None = all)."""
        lut = np.zeros(n, np.int32)
        if kept is None:
            lut[1:] = 1
        else:
            lut[list(kept)] = 1
        if len(self._room_cells) == 0:
            return np.zeros(len(self.rooms))
        reach = np.concatenate([[0], np.cumsum(lut[labels.ravel()[self._room_cells]])])
        return (reach[self._room_starts[1:]] - reach[self._room_starts[:-1]]).astype(float) * self.world.resolution ** 2

    def _reachable(self, passable: np.ndarray) -> bool:
        n, labels = cv2.connectedComponents(passable.astype(np.uint8), connectivity=8)
        kept = set()
        for group in self._groups:
            labs = {self._label_at(labels, a) for a in group}
            if len(labs) != 1 or 0 in labs:
                return False
            kept |= labs
        areas = self._room_areas(labels, n, kept if kept else None)
        return all(areas[k] >= self._room_min_area[r.index] for k, r in enumerate(self.rooms))

    def fits(self, footprint: Polygon, room: int | None) -> bool:
        if self.keepout.intersects(footprint):
            return False
        seen = set()
        for key in self._bucket_keys(footprint.bounds, 0.03):
            for k in self._buckets.get(key, ()):
                if k not in seen:
                    seen.add(k)
                    if footprint.distance(self._footprints[k]) < 0.03:
                        return False
        inner = footprint.buffer(-self.world.resolution)
        win, cells = rasterize_window(self.world, inner if not inner.is_empty else footprint)
        if not cells.any():
            return False
        if (self.world.cells[win][cells] != FREE).any() or self.blocked[win][cells].any():
            return False
        if room is not None and not self.rooms[room].mask[win][cells].all():
            return False
        return True

    def _passable_without(self, footprint: Polygon) -> tuple[np.ndarray, tuple, np.ndarray]:
        """The passable cells once `footprint` is blocked, and the footprint's window and cells."""
        reach = self.robot_radius + self.clearance_margin
        pad = int(math.ceil(reach / self.world.resolution)) + 2
        win, foot = rasterize_window(self.world, footprint, pad=pad)
        # Distance to the footprint within its padded window: cells within `reach` of it lose passability.
        near = cv2.distanceTransform((~foot).astype(np.uint8), cv2.DIST_L2, 5) * self.world.resolution <= reach
        passable = self._passable.copy()
        passable[win] &= ~near
        return passable, win, foot

    def place(self, piece: Piece, check_reachable: bool = True) -> bool:
        if not self.fits(piece.footprint, piece.room if piece.category == "furniture" else None):
            return False
        passable, win, foot = self._passable_without(piece.footprint)
        if check_reachable and not self._reachable(passable):
            return False
        self._passable = passable
        self.blocked[win] |= foot
        piece.parts = section(piece.solids, self.section_height)
        for p in piece.parts:
            pw, pm = rasterize_window(self.world, p)
            self.world.cells[pw][pm] = OCCUPIED
        self._index(piece.footprint)
        self.pieces.append(piece)
        return True


def _moved(solids: list[Solid], tf) -> list[Solid]:
    return [Solid(tf(s.polygon), s.z0, s.z1) for s in solids]


def _against(face: Face, s: float, gap: float, w: float, d: float, solids: list[Solid], angle: float):
    """Maps a piece's (u, v) frame onto a face: u along it from s, v into the room from the gap."""
    t, n = face.direction, -face.normal
    origin = face.p0 + s * t + gap * n

    def tf(g):
        g = affinity.rotate(g, angle, origin=(w / 2, 0), use_radians=True)
        m = [t[0], n[0], t[1], n[1], origin[0], origin[1]]
        return affinity.affine_transform(g, m)
    front = origin + (w / 2) * t + d * n
    return tf(_rect(0, 0, w, d)), _moved(solids, tf), (float(front[0]), float(front[1]), float(n[0]), float(n[1]))


def _try_wall_piece(f: Furnisher, room: Room, faces: list[Face], kind: str, rng: np.random.Generator,
                    tries: int = 30):
    """One piece of `kind` against a random free stretch of one of the faces; the piece or None."""
    widths, depths, model, heights = WALL_PIECES[kind]
    for _ in range(tries):
        face = faces[int(rng.integers(len(faces)))]
        w, d = float(rng.choice(widths)), float(rng.choice(depths))
        if w > face.length - 0.05:
            continue
        s = float(rng.uniform(0.0, face.length - w))
        solids, occl = _solids(model, w, d, float(f.detail_rng.choice(heights)), rng)
        gap = float(rng.uniform(0.01, 0.04))
        angle = float(rng.normal(0.0, math.radians(1.0)))
        foot, world_solids, front = _against(face, s, gap, w, d, solids, angle)
        piece = _piece(kind, "furniture", foot, world_solids, room.index, occl, w, front)
        if f.place(piece):
            return piece
    return None


def furnish_walls(f: Furnisher, faces_by_room: dict[int, list[Face]], target: float, rng: np.random.Generator) -> dict:
    """Furnishes each room along its walls: its essential pieces first, then pieces from its plan until
    `target` of its wall length is hidden (half that in corridors). Returns per room (hidden, total) metres."""
    result = {}
    for room in f.rooms:
        faces = [fc for fc in faces_by_room.get(room.index, []) if fc.length >= 0.5]
        total = sum(fc.length for fc in faces)
        hidden = 0.0
        if faces:
            plan, _ = ROOM_PLANS[room.kind]
            goal = target * (CORRIDOR_COVERAGE if room.kind == "corridor" else 1.0) * total
            used: dict[str, int] = {}
            for kind in ESSENTIALS[room.kind]:
                piece = _try_wall_piece(f, room, faces, kind, rng)
                if piece:
                    used[kind] = used.get(kind, 0) + 1
                    hidden += piece.occlusion * piece.wall_length
            kinds = list(plan)
            weights = np.array([plan[k] for k in kinds], float)
            failures = 0
            while hidden < goal and failures < 12:
                avail = [i for i, k in enumerate(kinds) if used.get(k, 0) < MAX_PER_ROOM.get(k, 1000)]
                if not avail:
                    break
                wts = weights[avail] / weights[avail].sum()
                kind = kinds[avail[int(rng.choice(len(avail), p=wts))]]
                piece = _try_wall_piece(f, room, faces, kind, rng)
                if piece is None:
                    failures += 1
                    continue
                used[kind] = used.get(kind, 0) + 1
                hidden += piece.occlusion * piece.wall_length
        result[room.index] = (hidden, total)
    return result


def _free_spots(f: Furnisher, room: Room, kind: str, rng: np.random.Generator, n: int):
    """Candidate (x, y, angle) for a free-standing piece: plants and armchairs near a wall, office chairs at a
    desk, dining sets anywhere in the room."""
    xs, ys = f.world.cell_centers()
    if kind == "office_chair":
        desks = [p for p in f.pieces if p.room == room.index and p.kind == "desk" and p.front]
        out = []
        for _ in range(n if desks else 0):
            x, y, nx, ny = desks[int(rng.integers(len(desks)))].front
            off = float(rng.uniform(0.15, 0.45))
            side = float(rng.uniform(-0.3, 0.3))
            out.append((x + nx * off - ny * side, y + ny * off + nx * side, float(rng.uniform(0, 2 * math.pi))))
        return out
    mask = room.mask
    if kind in ("plant", "armchair"):
        wall_dist = cv2.distanceTransform(mask.astype(np.uint8), cv2.DIST_L2, 5) * f.world.resolution
        mask = mask & (wall_dist > 0.2) & (wall_dist < 0.6)
    rows, cols = np.nonzero(mask)
    if len(rows) == 0:
        return []
    out = []
    for _ in range(n):
        i = int(rng.integers(len(rows)))
        a = float(rng.choice([0.0, math.pi / 2])) + float(rng.normal(0, 0.05)) if kind == "dining_set" \
            else float(rng.uniform(0, math.pi))
        out.append((float(xs[cols[i]]), float(ys[rows[i]]), a))
    return out


def furnish_free(f: Furnisher, rng: np.random.Generator, tries: int = 60) -> int:
    """Free-standing groups from each room's plan (dining sets, armchairs, plants, office chairs)."""
    placed = 0
    for room in f.rooms:
        _, groups = ROOM_PLANS[room.kind]
        for kind in groups:
            foot0, solids0 = free_group(kind, rng, f.detail_rng)
            for (x, y, a) in _free_spots(f, room, kind, rng, tries):
                def tf(g):
                    return affinity.translate(affinity.rotate(g, a, origin=(0, 0), use_radians=True), x, y)
                piece = _piece(kind, "furniture", tf(foot0), _moved(solids0, tf), room.index, 0.0)
                if f.place(piece):
                    placed += 1
                    break
    return placed


def scatter_clutter(f: Furnisher, density: float, rng: np.random.Generator) -> int:
    """Scenario 3's debris: about `density` pieces per m² of room floor, anywhere off the keep-out zones."""
    xs, ys = f.world.cell_centers()
    placed = 0
    # Candidate centres: floor that is still free and off the keep-out zones.
    keep = rasterize_polygon(f.world, f.keepout)
    for room in f.rooms:
        rows, cols = np.nonzero(room.mask & ~f.blocked & ~keep)
        if len(rows) == 0:
            continue
        want = int(round(density * room.area))
        for _ in range(want * 25):
            if want <= 0:
                break
            kind, foot0, solids0 = clutter_piece(rng, f.detail_rng)
            i = int(rng.integers(len(rows)))
            x, y, a = xs[cols[i]], ys[rows[i]], float(rng.uniform(0, 2 * math.pi))

            def tf(g):
                return affinity.translate(affinity.rotate(g, a, origin=(0, 0), use_radians=True), x, y)
            piece = _piece(kind, "clutter", tf(foot0), _moved(solids0, tf), room.index, 0.0)
            if f.place(piece):
                placed += 1
                want -= 1
    return placed
