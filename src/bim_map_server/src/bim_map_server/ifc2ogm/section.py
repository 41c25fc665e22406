"""Cut triangle meshes with a section plane and turn each element's cut into its polygons."""
from dataclasses import dataclass

import numpy as np
import shapely

PLANE_LIFT_M = 1e-6  # see cut_mesh
OUTLINE_GRID_M = 1e-6  # outline points this close are one (the rounding of two triangles' crossings)
# Gaps up to this wide in an element's outline (a missing triangle) are closed; wider open pieces (an open or
# non-manifold mesh) become bands HAIRLINE_M wide: thin parts, which keep the cells along their centre line.
OUTLINE_GAP_M = 0.05
HAIRLINE_M = 0.001


@dataclass(frozen=True)
class SectionPlane:
    """The plane a storey is cut with; its normal points up (nz > 0)."""

    point: tuple
    normal: tuple

    @classmethod
    def horizontal(cls, z, x=0.0, y=0.0):
        return cls((float(x), float(y), float(z)), (0.0, 0.0, 1.0))

    def z_at(self, x, y):
        """Height of the plane above world (x, y): where a vertical line meets it."""
        px, py, pz = self.point
        nx, ny, nz = self.normal
        return pz - (nx * (np.asarray(x) - px) + ny * (np.asarray(y) - py)) / nz

    def signed_distance(self, vertices):
        return (vertices - np.asarray(self.point)) @ np.asarray(self.normal)


def cut_mesh(vertices, triangles, plane):
    """Segments (K, 2, 2) where the plane crosses the triangles, projected onto world XY.

    Every crossed triangle has exactly one vertex on its own side and yields exactly one segment.
    The plane is lifted by a micrometre so that a slab whose top lies in it (TST's Level 2 floor
    ends exactly at elevation + 0.3 m) counts as touched, not cut, whatever the rounding.
    """
    distance = plane.signed_distance(vertices) - PLANE_LIFT_M
    if distance.min() >= 0.0 or distance.max() < 0.0:
        return np.empty((0, 2, 2))
    above = distance >= 0.0
    count = above[triangles].sum(axis=1)
    crossed = (count == 1) | (count == 2)
    if not crossed.any():
        return np.empty((0, 2, 2))
    tri = triangles[crossed]
    side = above[tri]
    lonely = np.where(count[crossed] == 1, side.argmax(axis=1), side.argmin(axis=1))
    rows = np.arange(len(tri))
    a = tri[rows, lonely]
    b = tri[rows, (lonely + 1) % 3]
    c = tri[rows, (lonely + 2) % 3]

    def crossing(i, j):
        # From the lower vertex index: the two triangles sharing an edge give bitwise the same point, so
        # the outline closes exactly.
        i, j = np.minimum(i, j), np.maximum(i, j)
        t = distance[i] / (distance[i] - distance[j])
        return vertices[i, :2] + t[:, None] * (vertices[j, :2] - vertices[i, :2])

    return np.stack([crossing(a, b), crossing(a, c)], axis=1)


def _odd_crossings(segments, x, y):
    """Votes of four axis rays from (x, y): True where a ray crosses the segments an odd number of times."""
    x1, y1 = segments[:, 0, 0], segments[:, 0, 1]
    x2, y2 = segments[:, 1, 0], segments[:, 1, 1]
    votes = []
    spans_y = (y1 > y) != (y2 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_hit = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
    votes.append(np.count_nonzero(spans_y & (x_hit > x)) % 2 == 1)
    votes.append(np.count_nonzero(spans_y & (x_hit < x)) % 2 == 1)
    spans_x = (x1 > x) != (x2 > x)
    with np.errstate(divide="ignore", invalid="ignore"):
        y_hit = y1 + (x - x1) * (y2 - y1) / (x2 - x1)
    votes.append(np.count_nonzero(spans_x & (y_hit > y)) % 2 == 1)
    votes.append(np.count_nonzero(spans_x & (y_hit < y)) % 2 == 1)
    return votes


def _gap_closers(loose, tolerance):
    """Segments joining the free ends of open outline pieces to the nearest other free end within tolerance."""
    ends = []
    for chain in shapely.get_parts(shapely.line_merge(loose)):
        if not chain.is_closed and chain.length > 0.0:
            coords = np.asarray(chain.coords)[:, :2]
            ends += [coords[0], coords[-1]]
    if len(ends) < 2:
        return []
    ends = np.array(ends)
    gaps = np.linalg.norm(ends[:, None] - ends[None], axis=2)
    gaps[np.arange(len(ends)), np.arange(len(ends))] = np.inf
    joins, used = [], set()
    for flat in np.argsort(gaps, axis=None):
        i, j = np.unravel_index(flat, gaps.shape)
        if gaps[i, j] > tolerance:
            break
        if i not in used and j not in used:
            used.update((i, j))
            joins.append(shapely.LineString([ends[i], ends[j]]))
    return joins


def section_geometry(segments):
    """One element's cut as polygons: the faces its outline encloses, material where rays from them cross
    the outline an odd number of times (so the hole of a ring-shaped wall or a column's hollow stays out),
    whatever the order and direction of the segments. Gaps up to OUTLINE_GAP_M in the outline are closed;
    pieces that still enclose nothing (an open or non-manifold mesh) are kept as hairline bands, so such an
    element still gives its outline.
    """
    lines = shapely.linestrings(segments)
    lines = lines[shapely.length(lines) > 0.0]
    if not len(lines):
        return shapely.Polygon()
    noded = shapely.union_all(lines, grid_size=OUTLINE_GRID_M)  # nodes touching and overlapping segments
    faces, cuts, dangles, invalid = shapely.polygonize_full([noded])
    loose = shapely.union_all([cuts, dangles, invalid])
    closers = _gap_closers(loose, OUTLINE_GAP_M) if not loose.is_empty else []
    if closers:
        noded = shapely.union_all([noded, *closers], grid_size=OUTLINE_GRID_M)
        faces, cuts, dangles, invalid = shapely.polygonize_full([noded])
        loose = shapely.union_all([cuts, dangles, invalid])
        segments = np.concatenate([segments, [np.asarray(c.coords)[:, :2] for c in closers]])
    material = []
    for face in shapely.get_parts(faces):
        point = face.point_on_surface()
        if sum(_odd_crossings(segments, point.x, point.y)) >= 2:
            material.append(face)
    if not loose.is_empty:
        material.append(shapely.buffer(loose, HAIRLINE_M / 2, cap_style="flat"))
    return shapely.union_all(material) if material else shapely.Polygon()
