"""The 3D world model: S1-S3 as triangle meshes made from the IFC itself (ifc_world.py), with the
scenarios' edits done in 3D too: furniture and clutter as solids with their real heights, shifted and removed
partitions cut out of the IFC's walls (and the shifted ones built again where they stand), added partitions as
wall solids. simulate_run ray-casts the meshes at the LiDAR's height (Embree).

The planning (rooms, furniture placement, route, people) stays on the grid (scenario.py); this module turns
what it decided into geometry, and tells the planner what the IFC holds beyond its design map (furniture,
closed doors) through `obstacle_masks`.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
from shapely.geometry import LineString, Polygon, box

from .grid import GridMap
from .ifc_world import IfcStoreyWorld
from .mesh import OPAQUE, TriMesh, cut_out, prism, section_segments

WALL_HEIGHT = 2.5     # m: the height of partitions the scenarios add
ROBOT_BAND = (0.05, 1.2)  # m above the floor: what the robot's body would hit


@dataclass
class Worlds3D:
    meshes: dict[str, TriMesh]
    closed_doors: list[int] = field(default_factory=list)   # IFC ids of the doors closed in every world
    counts: dict[str, dict] = field(default_factory=dict)   # per world: what it holds (for results and tests)


def _clip_band(corners: np.ndarray, z0: float, z1: float) -> list[np.ndarray]:
    """The parts of triangles (K, 3, 3) between the heights z0 and z1, as polygons in xy (one per triangle)."""
    out = []
    for tri in corners:
        poly = [p for p in tri]
        for z, keep_above in ((z0, True), (z1, False)):
            res = []
            for i in range(len(poly)):
                a, b = poly[i], poly[(i + 1) % len(poly)]
                ina = a[2] >= z if keep_above else a[2] <= z
                inb = b[2] >= z if keep_above else b[2] <= z
                if ina:
                    res.append(a)
                if ina != inb and abs(b[2] - a[2]) > 1e-12:
                    res.append(a + (b - a) * ((z - a[2]) / (b[2] - a[2])))
            poly = res
            if not poly:
                break
        if len(poly) >= 2:
            out.append(np.asarray(poly)[:, :2])
    return out


def footprint_mask(mesh: TriMesh, grid: GridMap, floor_z: float, band=ROBOT_BAND) -> np.ndarray:
    """Cells under any part of the mesh within the robot's height band above the floor (what it cannot drive
    through: a table's top as much as its legs)."""
    mask = np.zeros(grid.cells.shape, np.uint8)
    corners = mesh.triangle_corners()
    if len(corners) == 0:
        return mask.astype(bool)
    z = corners[:, :, 2]
    sel = (z.max(axis=1) >= floor_z + band[0]) & (z.min(axis=1) <= floor_z + band[1])
    for poly in _clip_band(corners[sel], floor_z + band[0], floor_z + band[1]):
        c, r = grid.to_cell(poly[:, 0], poly[:, 1])
        pts = np.round(np.stack([c - 0.5, r - 0.5], axis=1) * 16).astype(np.int32)
        if len(pts) >= 3:
            cv2.fillPoly(mask, [pts], 1, lineType=cv2.LINE_8, shift=4)
        cv2.polylines(mask, [pts], True, 1, lineType=cv2.LINE_8, shift=4)
    return mask.astype(bool)


def section_mask(mesh: TriMesh, grid: GridMap, z: float) -> np.ndarray:
    """Cells the horizontal plane at height z crosses the mesh in (the outline the LiDAR sees)."""
    mask = np.zeros(grid.cells.shape, np.uint8)
    for seg in section_segments(mesh, z):
        c, r = grid.to_cell(seg[:, 0], seg[:, 1])
        pts = np.round(np.stack([c - 0.5, r - 0.5], axis=1) * 16).astype(np.int32)
        cv2.line(mask, tuple(pts[0]), tuple(pts[1]), 1, lineType=cv2.LINE_8, shift=4)
    return mask.astype(bool)


def _roles(mesh: TriMesh, roles: tuple[str, ...]) -> np.ndarray:
    """Triangles whose element has one of the roles (ifc_world labels "role:IfcClass")."""
    names = np.array([n.split(":", 1)[0] in roles for n in mesh.labels], bool)
    return names[mesh.label] if len(mesh.label) else np.zeros(0, bool)


def obstacle_masks(ifc: IfcStoreyWorld, laser_height: float, closed_doors: list[int] = ()):
    """The planner's view of what the IFC holds beyond its design map (scenario.build_scenarios' `obstacles`):
    (cells the LiDAR sees of it at its height, cells the robot cannot drive through)."""
    extra = ifc.mesh.select(_roles(ifc.mesh, ("furniture", "window", "extra")))
    for d in closed_doors:
        extra.extend(ifc.doors[d])

    def masks(grid: GridMap):
        seen = section_mask(extra, grid, ifc.floor_z + laser_height)
        # Everything physical counts for driving (a stair's first step, a low railing), not only the extras.
        blocked = footprint_mask(ifc.mesh, grid, ifc.floor_z) | footprint_mask(extra, grid, ifc.floor_z)
        return seen, blocked
    return masks


def doors_off_route(ifc: IfcStoreyWorld, route_xy: np.ndarray, clearance: float = 0.6) -> list[int]:
    """The doors the route does not pass through (their leaves' footprint farther than `clearance` from it)."""
    line = LineString(route_xy)
    out = []
    for eid, door in sorted(ifc.doors.items()):
        v = door.vertices
        if len(v) == 0:
            continue
        foot = box(v[:, 0].min(), v[:, 1].min(), v[:, 0].max(), v[:, 1].max())
        if foot.distance(line) > clearance:
            out.append(eid)
    return out


def _direction(change) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A change's face: its start point, outward normal and direction (as partitions.py's rectangles)."""
    p0, p1 = (np.asarray(p, float) for p in (change.get("face_a") or change["face"]))
    n = np.asarray(change.get("normal_a") or change["normal"], float)
    return p0, n, (p1 - p0) / max(np.linalg.norm(p1 - p0), 1e-12)


def _rect_along(p0, t, n, s0, s1, o0, o1) -> Polygon:
    """The rectangle s0..s1 along the face and o0..o1 out of its room (partitions.py's _rect)."""
    return Polygon([p0 + s0 * t + o0 * n, p0 + s1 * t + o0 * n, p0 + s1 * t + o1 * n, p0 + s0 * t + o1 * n])


def _wall_box(mesh: TriMesh, rect: Polygon, z0: float, z1: float, label: str) -> None:
    v, t = prism(rect, z0, z1)
    mesh.add(v, t, OPAQUE, label)


def _cap(mesh: TriMesh, a, b, z0: float, z1: float, label: str) -> None:
    """A vertical quad from a to b (xy) between z0 and z1: the end face of a wall that was cut."""
    v = np.array([[a[0], a[1], z0], [b[0], b[1], z0], [b[0], b[1], z1], [a[0], a[1], z1]])
    mesh.add(v, [[0, 1, 2], [0, 2, 3]], OPAQUE, label)


CUT_ROLES = ("design", "extra")  # what taking a wall out removes (its structure, claddings); not furniture


def apply_change(mesh: TriMesh, change: dict, floor_z: float) -> TriMesh:
    """One of scenario.py's wall changes (partitions.py's dicts) done to the 3D mesh."""
    kind = change["change"]
    p0, n, t = _direction(change)
    cuttable = {name for name in mesh.labels if name.split(":", 1)[0] in CUT_ROLES}
    eps = 0.002
    if kind in ("removed", "shifted"):
        s0, s1 = change["extent"]
        thick = float(change["thickness_m"])
        region = _rect_along(p0, t, n, s0 + eps, s1 - eps, -0.005, thick + 0.005)
        mesh, zr = cut_out(mesh, region, cuttable)
        z0, z1 = zr if zr is not None else (floor_z, floor_z + WALL_HEIGHT)
        if kind == "removed":
            for s in (s0 + eps, s1 - eps):
                _cap(mesh, p0 + s * t, p0 + s * t + thick * n, z0, z1, "bench:wall_end")
        else:
            off = float(change["offset_m"])
            # The wall stands `off` m further out of room a, as thick as before, its ends inside the junctions.
            _wall_box(mesh, _rect_along(p0, t, n, s0 - 0.01, s1 + 0.01, off, off + thick), z0, z1, "bench:wall_shifted")
    elif kind == "added":
        th = float(change["thickness_m"])
        length = float(np.linalg.norm(np.asarray(change["face"][1]) - np.asarray(change["face"][0])))
        door0, door1 = change["doorway"]
        lo, hi = change.get("span", [-0.6, length + 0.6])
        for a, b in ((lo, door0), (door1, hi)):
            if b - a > 1e-3:
                _wall_box(mesh, _rect_along(p0, t, n, a, b, -th / 2, th / 2), floor_z, floor_z + WALL_HEIGHT,
                          "bench:wall_added")
    return mesh


def _add_pieces(mesh: TriMesh, pieces, floor_z: float) -> None:
    for p in pieces:
        for s in p.solids:
            v, t = prism(s.polygon, floor_z + s.z0, floor_z + s.z1)
            mesh.add(v, t, OPAQUE, f"{p.category}:{p.kind}")


def build_worlds(ifc: IfcStoreyWorld, scen, closed_doors: list[int]) -> Worlds3D:
    """S1 (the IFC as it is, the chosen doors closed), S2 and S3 (their wall changes and pieces) in 3D."""
    s1 = ifc.mesh.copy()
    for d in closed_doors:
        s1.extend(ifc.doors[d])
    out = Worlds3D({"S1": s1}, list(closed_doors))
    for name in ("S2", "S3"):
        w = scen.worlds[name]
        m = s1
        for ch in w.changes:
            m = apply_change(m.copy() if m is s1 else m, ch, ifc.floor_z)
        m = m.copy() if m is s1 else m
        _add_pieces(m, w.pieces, ifc.floor_z)
        out.meshes[name] = m
    for name, m in out.meshes.items():
        out.counts[name] = {
            "triangles": int(m.triangle_count),
            "glass_triangles": int((m.surface == 1).sum()),
            "ifc_furniture": len(m.elements("furniture:")),
            "ifc_elements": len(m.elements()),
            "closed_doors": len(closed_doors),
            "bench_pieces": len(scen.worlds[name].pieces),
        }
    return out
