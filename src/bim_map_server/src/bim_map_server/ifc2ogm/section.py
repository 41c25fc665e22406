"""Cut triangle meshes with a section plane and turn each element's cut into filled map cells."""
from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage

from bim_map_server.ifc2ogm.frame import CV_SHIFT
from bim_map_server.ifc2ogm.raster import SubMask

PLANE_LIFT_M = 1e-6  # see cut_mesh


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


def fill_section(segments, frame):
    """Cells covered by one element's section, as a sub-mask over its bounding box.

    The segments are drawn as 8-connected lines, which a 4-connected flood from the box border cannot
    cross; so regions the flood does not reach are enclosed by the section outline, whatever the order
    of the segments. An enclosed region is material unless rays from it cross the outline an even
    number of times (the hole of a ring-shaped wall, a column's hollow): open or non-manifold meshes
    then still give their outline, and closed ones give their solid cut.
    """
    sub, uv = SubMask.covering(frame, segments.reshape(-1, 2))
    mask = sub.mask
    cv2.polylines(mask, sub.cv_points(uv).reshape(-1, 2, 2), False, 1, 1, cv2.LINE_8, CV_SHIFT)
    labels, count = ndimage.label(mask == 0)
    if count > 1:
        border = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
        enclosed = np.setdiff1d(np.arange(1, count + 1), border)
        if len(enclosed):
            first_cells = ndimage.minimum_position(labels, labels, enclosed)
            keep = np.zeros(count + 1, bool)
            for label_id, (r, c) in zip(enclosed, first_cells):
                x, y = frame.cell_center(sub.row0 + r, sub.col0 + c)
                keep[label_id] = sum(_odd_crossings(segments, x, y)) >= 2
            mask |= keep[labels].astype(np.uint8)
    return sub
