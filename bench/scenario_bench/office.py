"""Synthetic office buildings written as IFC (bim_map_server's IfcBuilder on ifcopenshell.api): a seed gives a
new, unseen office.

Each is one storey: a double-loaded corridor 30-60 m long between two rows of identical offices (the same
door, desk, chair and shelf in every one: the look-alikes a localizer must not confuse), a stair core (in the
middle of a row for some seeds: then the two wings mirror each other), meeting rooms with glass fronts on the
corridor, and an open-plan area at the corridor's end behind a glass partition, its facade a curtain wall of
glass panes and mullions. Every room is an IfcSpace with a name (Office, Corridor, Meeting room, Open-plan
office, Stair), furniture is IfcFurniture with its legs, panels and tops at real heights, windows sit above
a 0.9 m sill, doors are IfcDoor in openings.
"""
from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass

import numpy as np

WALL_H = 2.8        # m, floor to ceiling
EXT = 0.3           # exterior walls
CORR = 0.15         # corridor walls
PART = 0.1          # partitions between offices
DOOR_W, DOOR_H = 0.9, 2.1
GLASS_STYLE = ("Glass", (0.6, 0.75, 0.8), 0.9)   # name, colour, transparency


@dataclass
class OfficeLayout:
    seed: int
    corridor_length: float
    corridor_width: float
    depth_south: float
    depth_north: float
    module: float
    offices_south: int
    offices_north: int
    core_slot: int          # first of the two south slots the stair core takes
    core_centred: bool      # the core sits in the middle of its row: the two wings mirror each other
    meeting_slots: list     # north slots (pairs) that are meeting rooms
    open_plan_width: float
    door_offset: float      # m from an office's west partition to its door (the same in every office)

    def describe(self) -> dict:
        return asdict(self)


def layout_for(seed: int) -> OfficeLayout:
    rng = np.random.default_rng([seed, 0x0FF1CE])
    module = float(rng.choice([2.7, 3.0, 3.3, 3.6]))
    n = int(rng.integers(int(math.ceil(30.0 / module)), int(60.0 / module) + 1))
    length = n * module
    centred = bool(rng.random() < 0.5)
    core = n // 2 - 1 if centred else int(rng.integers(1, n - 3))
    meetings = []
    candidates = list(range(1, n - 2, 2))
    rng.shuffle(candidates)
    for c in candidates[:int(rng.integers(1, 3))]:
        meetings.append(int(c))
    return OfficeLayout(seed=seed, corridor_length=length, corridor_width=float(rng.uniform(1.8, 2.4)),
                        depth_south=float(rng.uniform(4.0, 5.5)), depth_north=float(rng.uniform(4.0, 5.5)),
                        module=module, offices_south=n, offices_north=n, core_slot=core, core_centred=centred,
                        meeting_slots=sorted(meetings), open_plan_width=float(rng.uniform(8.0, 14.0)),
                        door_offset=float(rng.uniform(0.25, module - DOOR_W - 0.25)))


def _desk(b, x0, y0, w, d, along_x=True):
    """A desk's solids (in world coordinates): two side panels, a drawer pedestal, the top."""
    panel, top = 0.03, 0.03
    if along_x:
        rects = [((x0, y0, x0 + panel, y0 + d), 0.0, 0.72), ((x0 + w - panel, y0, x0 + w, y0 + d), 0.0, 0.72),
                 ((x0 + panel, y0 + 0.05, x0 + panel + 0.4, y0 + d - 0.05), 0.05, 0.6),
                 ((x0, y0, x0 + w, y0 + d), 0.72, 0.72 + top)]
    else:
        rects = [((x0, y0, x0 + d, y0 + panel), 0.0, 0.72), ((x0, y0 + w - panel, x0 + d, y0 + w), 0.0, 0.72),
                 ((x0 + 0.05, y0 + panel, x0 + d - 0.05, y0 + panel + 0.4), 0.05, 0.6),
                 ((x0, y0, x0 + d, y0 + w), 0.72, 0.72 + top)]
    return [b.rect_solid(r, z0, z1) for r, z0, z1 in rects]


def _chair(b, cx, cy):
    """An office chair: star base (as a low square), gas column, seat, backrest."""
    return [b.rect_solid((cx - 0.3, cy - 0.3, cx + 0.3, cy + 0.3), 0.03, 0.1),
            b.rect_solid((cx - 0.04, cy - 0.04, cx + 0.04, cy + 0.04), 0.1, 0.45),
            b.rect_solid((cx - 0.24, cy - 0.24, cx + 0.24, cy + 0.24), 0.45, 0.53),
            b.rect_solid((cx - 0.22, cy + 0.2, cx + 0.22, cy + 0.25), 0.55, 1.0)]


def _table_with_chairs(b, x0, y0, w, d):
    solids = [b.rect_solid((x, y, x + 0.06, y + 0.06), 0.0, 0.72)
              for x in (x0 + 0.05, x0 + w - 0.11) for y in (y0 + 0.05, y0 + d - 0.11)]
    solids.append(b.rect_solid((x0, y0, x0 + w, y0 + d), 0.72, 0.76))
    n = max(1, int(w / 0.7))
    for k in range(n):
        cx = x0 + (k + 0.5) * w / n
        for cy in (y0 - 0.3, y0 + d + 0.3):
            solids += [b.rect_solid((cx + dx, cy + dy, cx + dx + 0.03, cy + dy + 0.03), 0.0, 0.45)
                       for dx in (-0.2, 0.17) for dy in (-0.2, 0.17)]
            solids.append(b.rect_solid((cx - 0.22, cy - 0.22, cx + 0.22, cy + 0.22), 0.43, 0.47))
    return solids


def write_office(path: str, seed: int) -> OfficeLayout:
    """Writes the office of `seed` to `path` (IFC4, metres); returns its layout."""
    from bim_map_server.ifc_builder import IfcBuilder

    lay = layout_for(seed)
    b = IfcBuilder(f"Synthetic office {seed}")
    st = b.storey("Ground floor", 0.0)
    L, cw, ds, dn, m = lay.corridor_length, lay.corridor_width, lay.depth_south, lay.depth_north, lay.module
    # y: south facade, south offices, corridor, north offices, north facade.
    ys0 = EXT
    ys1 = ys0 + ds                    # south offices' corridor wall starts
    yc0 = ys1 + CORR                  # corridor
    yc1 = yc0 + cw
    yn0 = yc1 + CORR                  # north offices
    yn1 = yn0 + dn
    ytot = yn1 + EXT
    x0 = EXT                          # the wing from x0 to x0 + L
    xw1 = x0 + L
    xo0 = xw1 + CORR                  # open plan
    xo1 = xo0 + lay.open_plan_width
    xtot = xo1 + EXT
    b.box("IfcSlab", "floor slab", st, (0.0, 0.0, xtot, ytot), -0.25, 0.0, predefined_type="FLOOR")

    def wall(name, rect, style=None, material=None):
        w = b.box("IfcWall", name, st, rect, 0.0, WALL_H, style=style)
        if material:
            b.material(w, material)
        return w

    def door_in(host, rect, name):
        o = b.opening(host, rect, 0.0, DOOR_H, name + " opening")
        xa, ya, xb, yb = rect
        if xb - xa > yb - ya:
            mid = (ya + yb) / 2
            leaf = (xa, mid - 0.02, xb, mid + 0.02)
        else:
            mid = (xa + xb) / 2
            leaf = (mid - 0.02, ya, mid + 0.02, yb)
        d = b.box("IfcDoor", name, st, leaf, 0.0, DOOR_H)
        b.fill(o, d)

    def window_in(host, rect, name, z0=0.9, z1=2.2):
        o = b.opening(host, rect, z0, z1, name + " opening")
        xa, ya, xb, yb = rect
        if xb - xa > yb - ya:
            mid = (ya + yb) / 2
            pane = (xa, mid - 0.01, xb, mid + 0.01)
        else:
            mid = (xa + xb) / 2
            pane = (mid - 0.01, ya, mid + 0.01, yb)
        win = b.box("IfcWindow", name, st, pane, z0, z1, style=GLASS_STYLE)
        b.fill(o, win)

    # Facades (the open plan's east facade is a curtain wall, below).
    south = wall("south facade", (0.0, 0.0, xtot, EXT))
    north = wall("north facade", (0.0, yn1, xtot, ytot))
    wall("west facade", (0.0, EXT, EXT, yn1))
    # Corridor walls along the wing; the wing's end wall towards the open plan, the corridor open into it.
    cs = wall("corridor wall south", (x0, ys1, xw1, yc0))
    cn = wall("corridor wall north", (x0, yc1, xw1, yn0))
    wall("wing end south", (xw1, EXT, xo0, yc0))
    wall("wing end north", (xw1, yc1, xo0, yn1))

    def slot_x(k):
        return x0 + k * m, x0 + (k + 1) * m

    spaces = []
    # South row: offices and the stair core (two slots).
    k = 0
    while k < lay.offices_south:
        xa, xb = slot_x(k)
        if k == lay.core_slot:
            xb = slot_x(k + 1)[1]
            wall("stair core west", (xa, ys0, xa + 0.2, ys1))
            wall("stair core east", (xb - 0.2, ys0, xb, ys1))
            door_in(cs, (xa + 0.5, ys1 - 0.05, xa + 0.5 + DOOR_W, yc0 + 0.05), "stair door")
            # The flight: steps of 0.28 x 0.175 m along x against the facade.
            steps = []
            for s in range(12):
                sx = xa + 0.5 + s * 0.28
                steps.append(b.rect_solid((sx, ys0 + 0.1, sx + 0.28, ys0 + 1.3), 0.0, 0.175 * (s + 1)))
            b.element("IfcStairFlight", "stair flight", st, steps, np.eye(4))
            spaces.append(("S.01", "Stair", [(xa + 0.2, ys0), (xb - 0.2, ys0), (xb - 0.2, ys1), (xa + 0.2, ys1)]))
            k += 2
            continue
        if k > 0 and k != lay.core_slot + 2:
            wall(f"partition S{k}", (xa - PART / 2, ys0, xa + PART / 2, ys1))
        door_in(cs, (xa + lay.door_offset, ys1 - 0.05, xa + lay.door_offset + DOOR_W, yc0 + 0.05), f"door S{k}")
        window_in(south, (xa + 0.5, -0.05, xb - 0.5, EXT + 0.05), f"window S{k}")
        # Identical furniture: desk at the window, chair, shelf on the east partition.
        b.element("IfcFurniture", f"desk S{k}", st, _desk(b, xa + 0.4, ys0 + 0.05, 1.6, 0.8), np.eye(4))
        b.element("IfcFurniture", f"chair S{k}", st, _chair(b, xa + 1.2, ys0 + 1.25), np.eye(4))
        b.element("IfcFurniture", f"shelf S{k}", st, [b.rect_solid((xb - PART / 2 - 0.4, ys1 - 1.4, xb - PART / 2,
                                                                      ys1 - 0.4), 0.0, 1.8)], np.eye(4))
        spaces.append((f"S.{k + 1:02d}", "Office", [(xa + PART / 2, ys0), (xb - PART / 2, ys0),
                                                     (xb - PART / 2, ys1), (xa + PART / 2, ys1)]))
        k += 1
    # North row: offices and meeting rooms (two slots, a glass front).
    k = 0
    while k < lay.offices_north:
        xa, xb = slot_x(k)
        if k in lay.meeting_slots and k + 1 < lay.offices_north:
            xb = slot_x(k + 1)[1]
            if k > 0:
                wall(f"partition N{k}", (xa - PART / 2, yn0, xa + PART / 2, yn1))
            # The corridor wall gives way to a glass front (floor to ceiling) with a door in it.
            b.opening(cn, (xa + PART / 2, yc1 - 0.05, xb - PART / 2, yn0 + 0.05), 0.0, WALL_H, f"meeting front N{k}")
            front = wall(f"meeting glass front N{k}", (xa + PART / 2, yc1 + 0.05, xb - PART / 2, yc1 + 0.1),
                         style=GLASS_STYLE, material="Glass")
            door_in(front, (xa + 0.4, yc1, xa + 0.4 + DOOR_W, yc1 + 0.15), f"meeting door N{k}")
            b.element("IfcFurniture", f"meeting table N{k}", st,
                      _table_with_chairs(b, xa + 0.8, yn0 + dn / 2 - 0.5, xb - xa - 1.6, 1.0), np.eye(4))
            window_in(north, (xa + 0.5, yn1 - 0.05, xb - 0.5, ytot + 0.05), f"window N{k}")
            spaces.append((f"N.{k + 1:02d}", "Meeting room", [(xa + PART / 2, yn0), (xb - PART / 2, yn0),
                                                               (xb - PART / 2, yn1), (xa + PART / 2, yn1)]))
            k += 2
            continue
        if k > 0:
            wall(f"partition N{k}", (xa - PART / 2, yn0, xa + PART / 2, yn1))
        door_in(cn, (xa + lay.door_offset, yc1 - 0.05, xa + lay.door_offset + DOOR_W, yn0 + 0.05), f"door N{k}")
        window_in(north, (xa + 0.5, yn1 - 0.05, xb - 0.5, ytot + 0.05), f"window N{k}")
        b.element("IfcFurniture", f"desk N{k}", st, _desk(b, xa + 0.4, yn1 - 0.85, 1.6, 0.8), np.eye(4))
        b.element("IfcFurniture", f"chair N{k}", st, _chair(b, xa + 1.2, yn1 - 1.25), np.eye(4))
        b.element("IfcFurniture", f"shelf N{k}", st, [b.rect_solid((xb - PART / 2 - 0.4, yn0 + 0.4, xb - PART / 2,
                                                                      yn0 + 1.4), 0.0, 1.8)], np.eye(4))
        spaces.append((f"N.{k + 1:02d}", "Office", [(xa + PART / 2, yn0), (xb - PART / 2, yn0),
                                                     (xb - PART / 2, yn1), (xa + PART / 2, yn1)]))
        k += 1
    # The wing's west end: the corridor's end wall is the west facade.
    spaces.append(("C.01", "Corridor", [(x0, yc0), (xw1, yc0), (xw1, yc1), (x0, yc1)]))

    # Open plan: desk clusters, a glass-walled quiet room in its north-east corner, a curtain-wall facade on
    # the east (glass panes between mullions).
    qx, qy = xo1 - 3.5, yn1 - 3.0
    wall("quiet room glass west", (qx, qy, qx + 0.04, yn1), style=GLASS_STYLE, material="Glass")
    qs = wall("quiet room glass south", (qx, qy, xo1, qy + 0.04), style=GLASS_STYLE, material="Glass")
    door_in(qs, (qx + 0.6, qy - 0.05, qx + 0.6 + DOOR_W, qy + 0.09), "quiet room door")
    b.element("IfcFurniture", "quiet room desk", st, _desk(b, qx + 1.2, yn1 - 0.85, 1.6, 0.8), np.eye(4))
    spaces.append(("O.02", "Quiet room", [(qx + 0.04, qy + 0.04), (xo1, qy + 0.04), (xo1, yn1), (qx + 0.04, yn1)]))
    cwall = b.api.root.create_entity(b.f, ifc_class="IfcCurtainWall", name="east curtain wall")
    b.api.spatial.assign_container(b.f, products=[cwall], relating_structure=st)
    parts = []
    ny = max(2, int(round((yn1 - EXT) / 1.5)))
    edges = np.linspace(EXT, yn1, ny + 1)
    for i in range(ny + 1):
        y = float(edges[i])
        parts.append(b.box("IfcMember", f"mullion {i}", None, (xo1, y - 0.03, xo1 + 0.15, y + 0.03), 0.0, WALL_H))
    for i in range(ny):
        pane = b.box("IfcPlate", f"pane {i}", None, (xo1 + 0.06, float(edges[i]) + 0.03, xo1 + 0.08,
                                                     float(edges[i + 1]) - 0.03), 0.0, WALL_H, style=GLASS_STYLE)
        b.material(pane, "Glass")
        parts.append(pane)
    b.api.aggregate.assign_object(b.f, products=parts, relating_object=cwall)
    rows = int((lay.open_plan_width - 2.0) // 3.4)
    cols = int((yn1 - EXT - 2.0) // 3.0)
    for r in range(rows):
        for c in range(cols):
            cx, cy = xo0 + 1.6 + r * 3.4, EXT + 1.5 + c * 3.0
            if cx + 2.0 > qx and cy + 2.5 > qy:
                continue  # the quiet room stands there
            solids = _desk(b, cx, cy, 1.6, 0.8) + _desk(b, cx, cy + 0.8, 1.6, 0.8)
            b.element("IfcFurniture", f"desk cluster {r}.{c}", st, solids, np.eye(4))
            b.element("IfcFurniture", f"chairs {r}.{c}", st, _chair(b, cx + 0.8, cy - 0.45) + _chair(b, cx + 0.8, cy + 2.05),
                      np.eye(4))
    spaces.append(("O.01", "Open-plan office", [(xo0, EXT), (xo1, EXT), (xo1, qy), (qx, qy), (qx, yn1), (xo0, yn1)]))
    for name, long_name, outline in spaces:
        b.space(name, long_name, st, outline, 0.0, WALL_H - 0.1)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    tmp = path + f".tmp{os.getpid()}.ifc"
    b.write(tmp)
    os.replace(tmp, path)
    return lay
