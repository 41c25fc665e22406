"""Furniture and clutter: a catalogue of real-sized pieces and their placement in rooms.

Every piece has a footprint (what the robot must drive around) and parts (what a LiDAR about 0.3 m above
the floor sees: the whole footprint of a cabinet or bed, only the legs of a table or chair, the side panels
and drawer pedestal of a desk). Pieces stand against wall faces (rooms.py) or free in a room; a placement is
kept only if it stays inside its room, off other pieces and doors, and leaves every room reachable for the
robot.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np
from shapely import affinity
from shapely.geometry import Point, Polygon, box
from shapely.ops import unary_union

from .grid import FREE, OCCUPIED, GridMap, rasterize_polygon
from .rooms import Face, Room


@dataclass
class Piece:
    kind: str
    category: str          # "furniture" or "clutter"
    footprint: Polygon     # seen from above
    parts: list            # shapely polygons at LiDAR height
    room: int
    occlusion: float       # share of the width that hides the wall behind (for the coverage target)
    wall_length: float = 0.0  # m of wall it stands against (0 = free-standing)
    front: tuple | None = None  # wall pieces: (x, y) of the middle of the front edge and the unit normal into the room


# Catalogue: kind -> (widths along the wall [m], depths [m], model). Sizes of common products.
WALL_PIECES = {
    "shelf": ((0.8, 1.0), (0.3, 0.4), "solid"),
    "cabinet": ((0.6, 0.8, 1.2), (0.45, 0.6), "solid"),
    "filing_cabinet": ((0.45,), (0.6,), "solid"),
    "sideboard": ((1.2, 1.6, 1.8), (0.45,), "solid"),
    "wardrobe": ((1.0, 1.5, 2.0), (0.6,), "solid"),
    "desk": ((1.4, 1.6), (0.7, 0.8), "desk"),
    "bed": ((1.4, 1.6, 0.9), (2.0,), "solid"),
    "nightstand": ((0.45,), (0.4,), "solid"),
    "dresser": ((1.0, 1.2), (0.5,), "solid"),
    "sofa": ((1.8, 2.2), (0.9,), "solid"),
    "tv_board": ((1.6, 1.8), (0.4,), "solid"),
    "counter": ((1.2, 1.8, 2.4), (0.6,), "solid"),
    "fridge": ((0.6,), (0.65,), "solid"),
    "bathtub": ((1.7,), (0.75,), "solid"),
    "washbasin": ((0.6, 0.9), (0.45,), "solid"),
    "toilet": ((0.38,), (0.6,), "solid"),
    "shoe_cabinet": ((0.8, 1.2), (0.3,), "solid"),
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


def _parts(model: str, w: float, d: float, rng: np.random.Generator) -> tuple[list[Polygon], float]:
    """Parts at LiDAR height in the piece's frame (u along the wall 0..w, v into the room 0..d), and the
    share of the width that hides the wall."""
    if model == "solid":
        return [_rect(0, 0, w, d)], 1.0
    if model == "desk":
        panel = 0.03
        ped = 0.4
        side = rng.integers(2)
        px0 = panel if side == 0 else w - panel - ped
        return [_rect(0, 0, panel, d), _rect(w - panel, 0, w, d), _rect(px0, 0.05, px0 + ped, d - 0.05)], (ped + 2 * panel) / w
    raise ValueError(model)


def _legs(w: float, d: float, leg: float, inset: float = 0.03) -> list[Polygon]:
    return [_rect(x, y, x + leg, y + leg) for x in (inset, w - inset - leg) for y in (inset, d - inset - leg)]


def free_group(kind: str, rng: np.random.Generator) -> tuple[Polygon, list[Polygon]]:
    """A free-standing piece or group centred at the origin: (footprint, parts)."""
    if kind == "dining_set":
        w, d = (1.6, 0.9) if rng.random() < 0.6 else (1.2, 0.8)
        parts = [affinity.translate(p, -w / 2, -d / 2) for p in _legs(w, d, 0.06)]
        foot = [_rect(-w / 2, -d / 2, w / 2, d / 2)]
        cw = 0.45
        seats = [(-w / 4, -d / 2 - 0.25), (w / 4, -d / 2 - 0.25), (-w / 4, d / 2 + 0.25), (w / 4, d / 2 + 0.25)]
        for (cx, cy) in seats:
            parts += [affinity.translate(p, cx - cw / 2, cy - cw / 2) for p in _legs(cw, cw, 0.03)]
            foot.append(_rect(cx - cw / 2, cy - cw / 2, cx + cw / 2, cy + cw / 2))
        return unary_union(foot).convex_hull, parts
    if kind == "office_chair":
        return Point(0, 0).buffer(0.33, 16), [Point(0, 0).buffer(0.04, 8)]  # the gas column; the star base is lower
    if kind == "armchair":
        return _rect(-0.4, -0.4, 0.4, 0.4), [_rect(-0.4, -0.4, 0.4, 0.4)]
    if kind == "plant":
        r = float(rng.uniform(0.15, 0.22))
        pot = Point(0, 0).buffer(r, 16)
        return pot, [pot]
    raise ValueError(kind)


def clutter_piece(rng: np.random.Generator) -> tuple[str, Polygon, list[Polygon]]:
    """Debris and things left lying around (scenario 3): boxes, toppled shelves, fallen chairs, bags."""
    k = rng.choice(["box", "box", "box", "toppled_shelf", "fallen_chair", "bag", "rubble"])
    if k == "box":
        w, d = rng.uniform(0.25, 0.6, 2)
        p = _rect(-w / 2, -d / 2, w / 2, d / 2)
        return str(k), p, [p]
    if k == "toppled_shelf":
        w, d = rng.uniform(1.2, 1.9), rng.uniform(0.3, 0.4)
        p = _rect(-w / 2, -d / 2, w / 2, d / 2)
        return str(k), p, [p]
    if k == "fallen_chair":
        # Lying on its back: the backrest and seat edge at scan height as two bars.
        p1, p2 = _rect(-0.22, -0.45, 0.22, -0.40), _rect(-0.22, 0.0, 0.22, 0.05)
        return str(k), _rect(-0.25, -0.5, 0.25, 0.45), [p1, p2]
    if k == "bag":
        p = Point(0, 0).buffer(rng.uniform(0.15, 0.25), 12)
        return str(k), p, [p]
    pts = rng.uniform(-0.4, 0.4, (7, 2))
    p = Polygon(pts).convex_hull
    return "rubble", p, [p]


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

    def __post_init__(self):
        # The robot drives around the world's walls, unknown space and whole footprints (it cannot drive
        # under a table), while the LiDAR sees only the parts.
        if self.blocked is None:
            self.blocked = self.world.cells != FREE
        self.blocked = self.blocked.copy()
        self._footprints = [p.footprint for p in self.pieces]
        # Anchors that are connected now must stay connected (a storey may hold separate flats: each keeps
        # its own connections), and every room keeps a reachable share of its floor.
        _, labels = cv2.connectedComponents(self._passable(self.blocked).astype(np.uint8), connectivity=8)
        groups: dict[int, list] = {}
        for a in self.anchors:
            lab = self._label_at(labels, a)
            if lab > 0:
                groups.setdefault(lab, []).append(a)
        self._groups = list(groups.values())
        reachable = np.isin(labels, list(groups)) if groups else labels > 0
        self._room_min_area = {}
        for r in self.rooms:
            self._room_min_area[r.index] = min(2.0, 0.25 * float((reachable & r.mask).sum()) * self.world.resolution ** 2)

    def _label_at(self, labels: np.ndarray, xy) -> int:
        c, r = self.world.to_cell(xy[0], xy[1])
        c, r = int(c), int(r)
        return int(labels[r, c]) if 0 <= r < self.world.height and 0 <= c < self.world.width else 0

    def _passable(self, blocked: np.ndarray) -> np.ndarray:
        dist = cv2.distanceTransform((~blocked).astype(np.uint8), cv2.DIST_L2, 5) * self.world.resolution
        return dist > self.robot_radius + self.clearance_margin

    def _reachable(self, blocked: np.ndarray) -> bool:
        passable = self._passable(blocked)
        _, labels = cv2.connectedComponents(passable.astype(np.uint8), connectivity=8)
        kept = set()
        for group in self._groups:
            labs = {self._label_at(labels, a) for a in group}
            if len(labs) != 1 or 0 in labs:
                return False
            kept |= labs
        reachable = np.isin(labels, list(kept)) if kept else passable
        res2 = self.world.resolution ** 2
        for room in self.rooms:
            if float((reachable & room.mask).sum()) * res2 < self._room_min_area[room.index]:
                return False
        return True

    def fits(self, footprint: Polygon, room: int | None) -> bool:
        if footprint.intersects(self.keepout):
            return False
        for other in self._footprints:
            if footprint.distance(other) < 0.03:
                return False
        inner = footprint.buffer(-self.world.resolution)
        cells = rasterize_polygon(self.world, inner if not inner.is_empty else footprint)
        if not cells.any():
            return False
        if (self.world.cells[cells] != FREE).any():
            return False
        if room is not None and not self.rooms[room].mask[cells].all():
            return False
        return True

    def place(self, piece: Piece, check_reachable: bool = True) -> bool:
        if not self.fits(piece.footprint, piece.room if piece.category == "furniture" else None):
            return False
        foot = rasterize_polygon(self.world, piece.footprint)
        blocked = self.blocked | foot
        if check_reachable and not self._reachable(blocked):
            return False
        self.blocked = blocked
        for p in piece.parts:
            self.world.cells[rasterize_polygon(self.world, p)] = OCCUPIED
        self._footprints.append(piece.footprint)
        self.pieces.append(piece)
        return True


def _against(face: Face, s: float, gap: float, w: float, d: float, parts: list[Polygon], angle: float):
    """Maps a piece's (u, v) frame onto a face: u along it from s, v into the room from the gap."""
    t, n = face.direction, -face.normal
    origin = face.p0 + s * t + gap * n

    def tf(g):
        g = affinity.rotate(g, angle, origin=(w / 2, 0), use_radians=True)
        m = [t[0], n[0], t[1], n[1], origin[0], origin[1]]
        return affinity.affine_transform(g, m)
    front = origin + (w / 2) * t + d * n
    return tf(_rect(0, 0, w, d)), [tf(p) for p in parts], (float(front[0]), float(front[1]), float(n[0]), float(n[1]))


def _try_wall_piece(f: Furnisher, room: Room, faces: list[Face], kind: str, rng: np.random.Generator,
                    tries: int = 30):
    """One piece of `kind` against a random free stretch of one of the faces; the piece or None."""
    widths, depths, model = WALL_PIECES[kind]
    for _ in range(tries):
        face = faces[int(rng.integers(len(faces)))]
        w, d = float(rng.choice(widths)), float(rng.choice(depths))
        if w > face.length - 0.05:
            continue
        s = float(rng.uniform(0.0, face.length - w))
        parts, occl = _parts(model, w, d, rng)
        gap = float(rng.uniform(0.01, 0.04))
        angle = float(rng.normal(0.0, math.radians(1.0)))
        foot, world_parts, front = _against(face, s, gap, w, d, parts, angle)
        piece = Piece(kind, "furniture", foot, world_parts, room.index, occl, w, front)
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
            foot0, parts0 = free_group(kind, rng)
            for (x, y, a) in _free_spots(f, room, kind, rng, tries):
                def tf(g):
                    return affinity.translate(affinity.rotate(g, a, origin=(0, 0), use_radians=True), x, y)
                piece = Piece(kind, "furniture", tf(foot0), [tf(p) for p in parts0], room.index, 0.0)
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
            kind, foot0, parts0 = clutter_piece(rng)
            i = int(rng.integers(len(rows)))
            x, y, a = xs[cols[i]], ys[rows[i]], float(rng.uniform(0, 2 * math.pi))

            def tf(g):
                return affinity.translate(affinity.rotate(g, a, origin=(0, 0), use_radians=True), x, y)
            piece = Piece(kind, "clutter", tf(foot0), [tf(p) for p in parts0], room.index, 0.0)
            if f.place(piece):
                placed += 1
                want -= 1
    return placed
