"""Rasterize polygons and projected meshes into sub-masks of the map frame, and combine them."""
from dataclasses import dataclass

import cv2
import numpy as np

from bim_map_server.ifc2ogm.frame import CV_SHIFT, to_cv_points


@dataclass
class SubMask:
    """A boolean mask over the cells [row0, row0 + rows) x [col0, col0 + cols) of the map."""

    row0: int
    col0: int
    mask: np.ndarray

    @classmethod
    def covering(cls, frame, xy, margin=1):
        """An empty sub-mask over the cells of the points, plus a margin."""
        uv = frame.to_pixel(np.asarray(xy).reshape(-1, 2))
        col0 = int(np.floor(uv[:, 0].min())) - margin
        row0 = int(np.floor(uv[:, 1].min())) - margin
        col1 = int(np.floor(uv[:, 0].max())) + 1 + margin
        row1 = int(np.floor(uv[:, 1].max())) + 1 + margin
        return cls(row0, col0, np.zeros((row1 - row0, col1 - col0), np.uint8)), uv

    def cv_points(self, uv):
        return to_cv_points(uv, self.col0, self.row0)

    def intersect(self, other):
        """Cells set in both, over this mask's extent."""
        out = np.zeros_like(self.mask, dtype=bool)
        r0, c0 = max(self.row0, other.row0), max(self.col0, other.col0)
        r1 = min(self.row0 + self.mask.shape[0], other.row0 + other.mask.shape[0])
        c1 = min(self.col0 + self.mask.shape[1], other.col0 + other.mask.shape[1])
        if r0 < r1 and c0 < c1:
            mine = self.mask[r0 - self.row0 : r1 - self.row0, c0 - self.col0 : c1 - self.col0]
            theirs = other.mask[r0 - other.row0 : r1 - other.row0, c0 - other.col0 : c1 - other.col0]
            out[r0 - self.row0 : r1 - self.row0, c0 - self.col0 : c1 - self.col0] = mine.astype(bool) & theirs.astype(
                bool
            )
        return SubMask(self.row0, self.col0, out)

    def paint_into(self, target):
        """ORs the mask into a full-map layer, clipping at the map border."""
        height, width = target.shape
        r0, c0 = max(self.row0, 0), max(self.col0, 0)
        r1, c1 = min(self.row0 + self.mask.shape[0], height), min(self.col0 + self.mask.shape[1], width)
        if r0 < r1 and c0 < c1:
            target[r0:r1, c0:c1] |= self.mask[r0 - self.row0 : r1 - self.row0, c0 - self.col0 : c1 - self.col0].astype(
                bool
            )


def polygon_mask(frame, ring_xy):
    """Cells of a polygon, its outline included so that slivers thinner than a cell keep their cells."""
    sub, uv = SubMask.covering(frame, ring_xy)
    points = sub.cv_points(uv)
    cv2.fillPoly(sub.mask, [points], 1, cv2.LINE_8, CV_SHIFT)
    cv2.polylines(sub.mask, [points], True, 1, 1, cv2.LINE_8, CV_SHIFT)
    return sub


def projection_mask(frame, vertices, triangles):
    """Cells under a mesh seen from above (its footprint), concave parts and curves kept."""
    sub, uv = SubMask.covering(frame, vertices[:, :2])
    points = sub.cv_points(uv)[triangles]
    for triangle in points:  # one call per triangle: a single fillPoly would XOR overlapping ones
        cv2.fillConvexPoly(sub.mask, triangle, 1, cv2.LINE_8, CV_SHIFT)
    return sub
