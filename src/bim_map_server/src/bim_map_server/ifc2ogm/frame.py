"""The map frame shared by all storeys: origin, resolution, size, and world <-> cell transforms."""
import math
from dataclasses import dataclass

import numpy as np

from bim_map_server.cell_coverage import CellLayout


@dataclass(frozen=True)
class MapFrame:
    """A grid over world XY; image row 0 is the largest y, as in map_server's PGM."""

    origin_x: float  # world x of the lower-left corner of the lower-left cell
    origin_y: float
    resolution: float
    width: int
    height: int

    @classmethod
    def around(cls, xmin, ymin, xmax, ymax, resolution, padding):
        """The smallest grid-aligned frame holding the bounds plus padding on every side."""
        x0 = math.floor((xmin - padding) / resolution) * resolution
        y0 = math.floor((ymin - padding) / resolution) * resolution
        width = max(1, math.ceil((xmax + padding - x0) / resolution - 1e-9))
        height = max(1, math.ceil((ymax + padding - y0) / resolution - 1e-9))
        return cls(round(x0, 9), round(y0, 9), resolution, width, height)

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
