"""Occupancy grids in map_server conventions: loading, saving, world <-> cell, resampling.

Cells are held as an int8 array ``cells[row, col]`` with row 0 at the map origin (the lowest y), like
nav_msgs/OccupancyGrid: 0 free, 100 occupied, -1 unknown. Only maps without a rotated origin are supported
(ifc2ogm writes none).
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

import cv2
import numpy as np
import yaml

try:  # the project's one rasterization rule, from bim_map_server's Python package (install/setup.bash)
    from bim_map_server.cell_coverage import CellLayout, occupied_mask
except ImportError as e:  # pragma: no cover - a workspace that is not built or not sourced
    raise ImportError(f"scenario_bench needs bim_map_server's Python package ({e}): build the workspace "
                      "(scripts/build.sh) and source install/setup.bash, as bench/run does") from None

FREE = 0
OCCUPIED = 100
UNKNOWN = -1


class MapError(Exception):
    """A map file that cannot be used; the message names the file and the problem."""


@dataclass
class GridMap:
    cells: np.ndarray  # int8, shape (height, width), row 0 = lowest y
    resolution: float  # m per cell
    origin: tuple[float, float]  # world position of the lower-left corner of cell (0, 0)

    @property
    def height(self) -> int:
        return self.cells.shape[0]

    @property
    def width(self) -> int:
        return self.cells.shape[1]

    def copy(self) -> "GridMap":
        return GridMap(self.cells.copy(), self.resolution, self.origin)

    def to_cell(self, x, y):
        """Column and row (floats) of world points; floor() gives the cell."""
        return ((np.asarray(x) - self.origin[0]) / self.resolution, (np.asarray(y) - self.origin[1]) / self.resolution)

    def cell_centers(self):
        """World x of every column's centre and y of every row's centre."""
        xs = self.origin[0] + (np.arange(self.width) + 0.5) * self.resolution
        ys = self.origin[1] + (np.arange(self.height) + 0.5) * self.resolution
        return xs, ys

    def value_at(self, x: float, y: float) -> int:
        c, r = self.to_cell(x, y)
        c, r = int(math.floor(c)), int(math.floor(r))
        if not (0 <= r < self.height and 0 <= c < self.width):
            return UNKNOWN
        return int(self.cells[r, c])

    def free(self) -> np.ndarray:
        return self.cells == FREE

    def occupied(self) -> np.ndarray:
        return self.cells == OCCUPIED

    def resampled(self, resolution: float) -> "GridMap":
        """The same area on a finer grid (an integer factor finer): every cell split, geometry unchanged."""
        factor = self.resolution / resolution
        k = int(round(factor))
        if k < 1 or abs(factor - k) > 1e-6:
            raise ValueError(f"resolution {resolution} is not the map's {self.resolution} divided by an integer")
        cells = np.repeat(np.repeat(self.cells, k, axis=0), k, axis=1)
        return GridMap(cells, resolution, self.origin)

    def extent(self):
        """(xmin, xmax, ymin, ymax) in world metres."""
        return (self.origin[0], self.origin[0] + self.width * self.resolution,
                self.origin[1], self.origin[1] + self.height * self.resolution)


def load_map(yaml_path: str) -> GridMap:
    """Reads a map_server map (trinary or scale mode, negate honoured) into a GridMap."""
    try:
        with open(yaml_path) as f:
            meta = yaml.safe_load(f)
    except OSError as e:
        raise MapError(f"{yaml_path}: cannot read the map yaml: {e.strerror}") from None
    except yaml.YAMLError as e:
        raise MapError(f"{yaml_path}: not valid YAML: {e}") from None
    if not isinstance(meta, dict):
        raise MapError(f"{yaml_path}: expected a map_server yaml (image, resolution, origin, ...)")
    for key in ("image", "resolution", "origin"):
        if key not in meta:
            raise MapError(f"{yaml_path}: missing '{key}' (expected a map_server yaml)")
    origin = meta["origin"]
    if len(origin) != 3 or abs(float(origin[2])) > 1e-9:
        raise MapError(f"{yaml_path}: origin {origin}: only maps without a rotated origin are supported")
    image_path = os.path.join(os.path.dirname(os.path.abspath(yaml_path)), str(meta["image"]))
    img = cv2.imread(image_path, cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise MapError(f"{yaml_path}: cannot read the image '{image_path}'")
    p = img.astype(np.float64) / 255.0
    occ = p if int(meta.get("negate", 0)) else 1.0 - p
    cells = np.full(img.shape, UNKNOWN, np.int8)
    cells[occ > float(meta.get("occupied_thresh", 0.65))] = OCCUPIED
    cells[occ < float(meta.get("free_thresh", 0.196))] = FREE
    return GridMap(np.ascontiguousarray(cells[::-1]), float(meta["resolution"]), (float(origin[0]), float(origin[1])))


def save_map(grid: GridMap, stem: str) -> str:
    """Writes STEM.pgm (free 254, occupied 0, unknown 205) and STEM.yaml (trinary); returns the yaml path."""
    os.makedirs(os.path.dirname(os.path.abspath(stem)), exist_ok=True)
    img = np.full(grid.cells.shape, 205, np.uint8)
    img[grid.cells == FREE] = 254
    img[grid.cells == OCCUPIED] = 0
    pgm = stem + ".pgm"
    tmp = pgm + ".tmp.pgm"
    if not cv2.imwrite(tmp, img[::-1]):
        raise MapError(f"{pgm}: cannot write the image")
    os.replace(tmp, pgm)
    meta = (f"image: {os.path.basename(pgm)}\nresolution: {grid.resolution}\n"
            f"origin: [{grid.origin[0]}, {grid.origin[1]}, 0.0]\nnegate: 0\n"
            "occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n")
    with open(stem + ".yaml.tmp", "w") as f:
        f.write(meta)
    os.replace(stem + ".yaml.tmp", stem + ".yaml")
    return stem + ".yaml"


def rasterize_polygon(grid: GridMap, polygon) -> np.ndarray:
    """Boolean mask of the cells a shapely polygon (or multipolygon) occupies by the project's rule
    (bim_map_server.cell_coverage, as ifc2ogm's maps): at least half of the cell covered, and the centre
    line of parts too thin for that (a chair leg, a panel), so none of them is lost."""
    layout = CellLayout(grid.origin[0], grid.origin[1], grid.resolution, grid.width, grid.height)
    return occupied_mask(polygon, layout)


def rasterize_window(grid: GridMap, polygon, pad: int = 1) -> tuple[tuple[slice, slice], np.ndarray]:
    """rasterize_polygon on the polygon's bounding box only (plus `pad` cells): (rows, cols) slices into the
    grid and the mask there. Same cells, without a full-size mask per polygon."""
    if polygon.is_empty:
        return (slice(0, 0), slice(0, 0)), np.zeros((0, 0), bool)
    minx, miny, maxx, maxy = polygon.bounds
    res = grid.resolution
    c0 = max(0, int(math.floor((minx - grid.origin[0]) / res)) - pad)
    c1 = min(grid.width, int(math.ceil((maxx - grid.origin[0]) / res)) + pad + 1)
    r0 = max(0, int(math.floor((miny - grid.origin[1]) / res)) - pad)
    r1 = min(grid.height, int(math.ceil((maxy - grid.origin[1]) / res)) + pad + 1)
    if c1 <= c0 or r1 <= r0:
        return (slice(0, 0), slice(0, 0)), np.zeros((0, 0), bool)
    sub = GridMap(np.zeros((r1 - r0, c1 - c0), np.int8), res, (grid.origin[0] + c0 * res, grid.origin[1] + r0 * res))
    return (slice(r0, r1), slice(c0, c1)), rasterize_polygon(sub, polygon)
