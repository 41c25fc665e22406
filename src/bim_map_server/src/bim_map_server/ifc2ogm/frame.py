"""The map frame shared by all storeys: origin, resolution, size, and world <-> cell transforms."""
import math
from dataclasses import dataclass

import numpy as np

from bim_map_server.cell_coverage import CellLayout

# Segments within this angle of an axis count as faces parallel to it (grid_phase).
AXIS_TOLERANCE_RAD = math.radians(1.0)


def _phase_of(v, resolution):
    """v's offset from the multiples of the resolution, in [0, resolution), to a micrometre."""
    return round(v % resolution, 6) % resolution


def grid_phase(segments, resolution):
    """The sub-cell offset (x, y) in [0, resolution) at which cell boundaries best meet the faces.

    A face parallel to the y axis at x lands on the nearest cell boundary, up to half a cell off; with the
    boundaries at phase + k * resolution its error is the wrapped difference between x and the phase. The
    phase that makes the faces' errors smallest together is their circular mean on a circle of one cell's
    circumference (each face weighted by its length): it minimises the sum of L * (1 - cos(2 pi error / res)),
    about L * error^2 for small errors. The faces of a building drawn on a centimetre grid share few phases, so
    a grid starting at a multiple of the resolution can put all of them 1-2 cm off the same way. Faces at other
    angles do not depend on the phase in a way one offset could help; they are left out. `segments`: (n, 2, 2)
    world XY end points.
    """
    seg = np.asarray(segments, dtype=np.float64).reshape(-1, 2, 2)
    if not len(seg):
        return 0.0, 0.0
    d = seg[:, 1] - seg[:, 0]
    length = np.hypot(d[:, 0], d[:, 1])
    angle = np.abs(np.arctan2(d[:, 1], d[:, 0]))  # 0..pi
    along_x = np.minimum(angle, math.pi - angle) <= AXIS_TOLERANCE_RAD
    along_y = np.abs(angle - math.pi / 2) <= AXIS_TOLERANCE_RAD
    mid = 0.5 * (seg[:, 0] + seg[:, 1])
    out = []
    # Faces along y (x = const) set the x phase; faces along x set the y phase.
    for coord, mask in ((mid[:, 0], along_y), (mid[:, 1], along_x)):
        w = length[mask]
        if w.sum() <= 0.0:
            out.append(0.0)
            continue
        a = 2.0 * math.pi * coord[mask] / resolution
        c, s = float(np.sum(w * np.cos(a))), float(np.sum(w * np.sin(a)))
        if math.hypot(c, s) < 1e-9 * w.sum():  # phases cancel out: no preferred offset
            out.append(0.0)
            continue
        out.append(_phase_of(math.atan2(s, c) / (2.0 * math.pi) * resolution, resolution))
    return out[0], out[1]


@dataclass(frozen=True)
class MapFrame:
    """A grid over world XY; image row 0 is the largest y, as in map_server's PGM."""

    origin_x: float  # world x of the lower-left corner of the lower-left cell
    origin_y: float
    resolution: float
    width: int
    height: int

    @classmethod
    def around(cls, xmin, ymin, xmax, ymax, resolution, padding, phase=(0.0, 0.0)):
        """The smallest frame holding the bounds plus padding on every side whose cell boundaries lie at
        phase + k * resolution (phase in [0, resolution) per axis; 0: at multiples of the resolution)."""
        px, py = phase
        x0 = math.floor((xmin - padding - px) / resolution) * resolution + px
        y0 = math.floor((ymin - padding - py) / resolution) * resolution + py
        width = max(1, math.ceil((xmax + padding - x0) / resolution - 1e-9))
        height = max(1, math.ceil((ymax + padding - y0) / resolution - 1e-9))
        return cls(round(x0, 9), round(y0, 9), resolution, width, height)

    @property
    def phase(self):
        """The cell boundaries' offset (x, y) from the multiples of the resolution (grid_phase)."""
        return _phase_of(self.origin_x, self.resolution), _phase_of(self.origin_y, self.resolution)

    @property
    def top_y(self):
        return self.origin_y + self.height * self.resolution

    def to_pixel(self, xy):
        """Continuous (column, row) coordinates: cell (r, c) spans [c, c+1) x [r, r+1)."""
        xy = np.asarray(xy, dtype=np.float64)
        u = (xy[..., 0] - self.origin_x) / self.resolution
        v = (self.top_y - xy[..., 1]) / self.resolution
        return np.stack([u, v], axis=-1)

    def cell_of(self, x, y):
        """(row, column) of the cell holding a world point."""
        u, v = self.to_pixel([x, y])
        return int(math.floor(v)), int(math.floor(u))

    def cell_center(self, row, col):
        return (
            self.origin_x + (col + 0.5) * self.resolution,
            self.top_y - (row + 0.5) * self.resolution,
        )

    def cell_area(self):
        return self.resolution * self.resolution

    def cell_layout(self):
        """The frame for the shared rasterization (bim_map_server.cell_coverage), row 0 at the top."""
        return CellLayout(self.origin_x, self.origin_y, self.resolution, self.width, self.height, row0_at_top=True)
