"""Triangle meshes of the 3D worlds: solids from footprints, cutting walls out, the PLY file simulate_run reads.

A mesh keeps, per triangle, what it is made of for the laser (`surface`: 0 opaque, 1 glass, as
ogm2pgbm/mesh_world.h) and what it belongs to (`label`: an index into `labels`, e.g. "IfcWall",
"furniture:desk", "clutter:box"), so tests and pictures can count what the world holds.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import Polygon

OPAQUE = 0
GLASS = 1


@dataclass
class TriMesh:
    vertices: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))                 # (N, 3) float64, m
    triangles: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.int64))      # (M, 3)
    surface: np.ndarray = field(default_factory=lambda: np.zeros(0, np.uint8))             # (M,)
    label: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int32))               # (M,) into labels
    labels: list[str] = field(default_factory=list)
    element: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))             # (M,) IFC id, -1 = ours

    @property
    def triangle_count(self) -> int:
        return len(self.triangles)

    def copy(self) -> "TriMesh":
        return TriMesh(self.vertices.copy(), self.triangles.copy(), self.surface.copy(), self.label.copy(),
                       list(self.labels), self.element.copy())

    def label_of(self, name: str) -> int:
        if name not in self.labels:
            self.labels.append(name)
        return self.labels.index(name)

    def add(self, vertices: np.ndarray, triangles: np.ndarray, surface, label: str, element=-1) -> None:
        """Appends triangles (indices into `vertices`) with one surface kind (or one per triangle), a label and
        the IFC element they belong to (one, or one per triangle; -1 for what the bench made)."""
        vertices = np.asarray(vertices, float).reshape(-1, 3)
        triangles = np.asarray(triangles, np.int64).reshape(-1, 3)
        if len(triangles) == 0:
            return
        base = len(self.vertices)
        self.vertices = np.concatenate([self.vertices, vertices])
        self.triangles = np.concatenate([self.triangles, triangles + base])
        surf = np.broadcast_to(np.asarray(surface, np.uint8), (len(triangles),))
        self.surface = np.concatenate([self.surface, surf])
        self.label = np.concatenate([self.label, np.full(len(triangles), self.label_of(label), np.int32)])
        el = np.broadcast_to(np.asarray(element, np.int64), (len(triangles),))
        self.element = np.concatenate([self.element, el])

    def extend(self, other: "TriMesh") -> None:
        for k, name in enumerate(other.labels):
            sel = other.label == k
            if sel.any():
                self.add(other.vertices, other.triangles[sel], other.surface[sel], name, other.element[sel])
        self.compact()

    def select(self, keep: np.ndarray) -> "TriMesh":
        """The triangles where `keep` is true."""
        out = TriMesh(self.vertices, self.triangles[keep], self.surface[keep], self.label[keep], list(self.labels),
                      self.element[keep])
        out.compact()
        return out

    def compact(self) -> None:
        """Drops vertices no triangle uses."""
        if len(self.triangles) == 0:
            self.vertices = np.zeros((0, 3))
            return
        used, inverse = np.unique(self.triangles.ravel(), return_inverse=True)
        self.vertices = self.vertices[used]
        self.triangles = inverse.reshape(-1, 3).astype(np.int64)

    def elements(self, prefix: str = "") -> set[int]:
        """The IFC elements (ids) with triangles whose label starts with `prefix`."""
        sel = np.array([self.labels[k].startswith(prefix) for k in self.label], bool) if len(self.label) else np.zeros(0, bool)
        return set(int(e) for e in np.unique(self.element[sel]) if e >= 0)

    def count_labels(self, prefix: str) -> int:
        """How many distinct labels starting with `prefix` have triangles."""
        present = set(np.unique(self.label).tolist())
        return sum(1 for k, n in enumerate(self.labels) if n.startswith(prefix) and k in present)

    def triangle_corners(self) -> np.ndarray:
        """(M, 3, 3): the three corners of every triangle."""
        return self.vertices[self.triangles]

    def write_ply(self, path: str) -> None:
        """Binary little-endian PLY: double x, y, z; uchar-counted int vertex_indices; uchar surface."""
        header = ("ply\nformat binary_little_endian 1.0\n"
                  "comment bench 3D world: surface 0 opaque, 1 glass\n"
                  f"element vertex {len(self.vertices)}\nproperty double x\nproperty double y\nproperty double z\n"
                  f"element face {len(self.triangles)}\nproperty list uchar int vertex_indices\n"
                  "property uchar surface\nend_header\n")
        faces = np.zeros(len(self.triangles), dtype=[("n", "u1"), ("i", "<i4", 3), ("s", "u1")])
        faces["n"] = 3
        faces["i"] = self.triangles.astype("<i4")
        faces["s"] = self.surface
        with open(path, "wb") as f:
            f.write(header.encode("ascii"))
            f.write(np.ascontiguousarray(self.vertices, "<f8").tobytes())
            f.write(faces.tobytes())


def read_ply(path: str) -> TriMesh:
    """Reads what write_ply wrote (the tests' round trip)."""
    with open(path, "rb") as f:
        data = f.read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    head = data[:end].decode("ascii").splitlines()
    nv = int(next(l for l in head if l.startswith("element vertex")).split()[2])
    nf = int(next(l for l in head if l.startswith("element face")).split()[2])
    v = np.frombuffer(data, "<f8", 3 * nv, end).reshape(nv, 3)
    faces = np.frombuffer(data, dtype=[("n", "u1"), ("i", "<i4", 3), ("s", "u1")], count=nf, offset=end + 24 * nv)
    m = TriMesh()
    m.add(v, faces["i"], faces["s"], "mesh")
    return m


def _ring_triangles(polygon: Polygon) -> list[np.ndarray]:
    """The polygon (holes allowed) as 2D triangles (constrained Delaunay)."""
    tris = shapely.constrained_delaunay_triangles(polygon)
    return [np.asarray(t.exterior.coords)[:3] for t in getattr(tris, "geoms", []) if t.area > 1e-12]


def prism(polygon: Polygon, z0: float, z1: float) -> tuple[np.ndarray, np.ndarray]:
    """A vertical solid: the polygon extruded from z0 to z1, closed (sides, bottom and top)."""
    polygon = shapely.make_valid(polygon)
    polys = [polygon] if polygon.geom_type == "Polygon" else [g for g in getattr(polygon, "geoms", []) if g.geom_type == "Polygon"]
    verts, tris = [], []

    def quad(a, b):
        base = sum(len(v) for v in verts)
        verts.append(np.array([[a[0], a[1], z0], [b[0], b[1], z0], [b[0], b[1], z1], [a[0], a[1], z1]]))
        tris.extend([[base, base + 1, base + 2], [base, base + 2, base + 3]])

    for poly in polys:
        if poly.is_empty or poly.area <= 0:
            continue
        for ring in [poly.exterior, *poly.interiors]:
            c = np.asarray(ring.coords)
            for a, b in zip(c[:-1], c[1:]):
                if np.hypot(*(b - a)) > 1e-9:
                    quad(a, b)
        for t in _ring_triangles(poly):
            for z in (z0, z1):
                base = sum(len(v) for v in verts)
                verts.append(np.column_stack([t, np.full(3, z)]))
                tris.append([base, base + 1, base + 2])
    if not verts:
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64)
    return np.concatenate(verts), np.asarray(tris, np.int64)


def _split(tri: np.ndarray, n: np.ndarray, d: float) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Splits a 3D triangle by the vertical plane n . (x, y) = d: (pieces with n.p <= d, pieces with n.p > d)."""
    s = tri[:, :2] @ n - d
    eps = 1e-9
    if np.all(s <= eps):
        return [tri], []
    if np.all(s >= -eps):
        return [], [tri]
    # One vertex alone on one side: rotate so it is vertex 0.
    neg = s < 0
    lone = int(np.nonzero(neg)[0][0]) if neg.sum() == 1 else int(np.nonzero(~neg)[0][0])
    a, b, c = tri[lone], tri[(lone + 1) % 3], tri[(lone + 2) % 3]
    sa, sb, sc = s[lone], s[(lone + 1) % 3], s[(lone + 2) % 3]
    ab = a + (b - a) * (sa / (sa - sb))
    ac = a + (c - a) * (sa / (sa - sc))
    alone = [np.array([a, ab, ac])]
    pair = [np.array([ab, b, c]), np.array([ab, c, ac])]
    return (alone, pair) if sa < 0 else (pair, alone)


def cut_out(mesh: TriMesh, region: Polygon, labels: set[str] | None = None) -> tuple[TriMesh, tuple[float, float] | None]:
    """Removes what lies inside the vertical prism over a convex `region` (an as-built wall taken out).

    Triangles crossing the prism's sides are split along them, so what remains ends exactly at the region.
    Only triangles with a label in `labels` (all when None) are cut. Returns the new mesh and the z range of
    what was removed (None if nothing was)."""
    ring = np.asarray(region.convex_hull.exterior.coords)[:-1]
    if shapely.geometry.LinearRing(ring).is_ccw is False:
        ring = ring[::-1]
    # Inward-facing half-planes: inside means n . p <= d for every edge (n the outward normal).
    planes = []
    for a, b in zip(ring, np.roll(ring, -1, axis=0)):
        e = b - a
        n = np.array([e[1], -e[0]]) / max(np.hypot(*e), 1e-12)
        planes.append((n, float(n @ a)))
    lo, hi = ring.min(axis=0), ring.max(axis=0)
    corners = mesh.triangle_corners()
    tmin, tmax = corners[:, :, :2].min(axis=1), corners[:, :, :2].max(axis=1)
    touch = np.all(tmax >= lo - 1e-9, axis=1) & np.all(tmin <= hi + 1e-9, axis=1)
    if labels is not None:
        allowed = np.array([mesh.labels[k] in labels for k in range(len(mesh.labels))], bool)
        touch &= allowed[mesh.label] if len(allowed) else False
    if not touch.any():
        return mesh, None
    keep = mesh.select(~touch)
    removed_z = [np.inf, -np.inf]
    for t in np.nonzero(touch)[0]:
        outside, pieces = [], [corners[t]]
        for n, d in planes:
            inside_next = []
            for p in pieces:
                inn, out = _split(p, n, d)
                inside_next += inn
                outside += out
            pieces = inside_next
        for p in pieces:  # inside every half-plane: inside the region
            removed_z = [min(removed_z[0], float(p[:, 2].min())), max(removed_z[1], float(p[:, 2].max()))]
        for p in outside:
            if np.linalg.norm(np.cross(p[1] - p[0], p[2] - p[0])) > 1e-12:
                keep.add(p, [[0, 1, 2]], mesh.surface[t], mesh.labels[mesh.label[t]], mesh.element[t])
    return keep, (tuple(removed_z) if np.isfinite(removed_z[0]) else None)


def section_segments(mesh: TriMesh, z: float) -> np.ndarray:
    """(K, 2, 2): where the horizontal plane at height z cuts the triangles (the LiDAR's view of the world)."""
    c = mesh.triangle_corners()
    if len(c) == 0:
        return np.zeros((0, 2, 2))
    s = c[:, :, 2] - z
    cross = (s.min(axis=1) < 0) & (s.max(axis=1) > 0)
    out = []
    for tri, sv in zip(c[cross], s[cross]):
        pts = []
        for i in range(3):
            a, b, sa, sb = tri[i], tri[(i + 1) % 3], sv[i], sv[(i + 1) % 3]
            if (sa < 0) != (sb < 0):
                pts.append((a + (b - a) * (sa / (sa - sb)))[:2])
        if len(pts) == 2:
            out.append(pts)
    return np.asarray(out, float).reshape(-1, 2, 2)
