"""Polygons to grid cells by area coverage: the project's one rasterization rule.

A cell is occupied when the geometry covers at least half of its area, so a straight face lands within half
a cell of where it is. Parts of the geometry too thin for that rule to keep (glass, thin partitions,
railings, a chair leg straddling four cells) still get the cells along their centre line, a small piece the
one cell holding most of it. So nothing the geometry holds goes missing.

Used by ifc2ogm for every layer (structure, the doors-and-windows-closed layer) and by the scenario bench
for its world model (partitions, furniture, rooms). Plain numpy and shapely, no ROS, no IfcOpenShell.
"""
import math
from dataclasses import dataclass

import numpy as np
import shapely

RULE = "area coverage"
MIN_COVERAGE = 0.5
# Parts narrower than this (in cells) are thin. Area coverage alone keeps a cell of anything wider: a square
# of side sqrt(2) centred on a cell corner covers exactly half of each of its four cells, a band of one cell
# or more keeps at least half a cell in each column it crosses (tested), narrower ones can fall between cells.
THIN_WIDTH_CELLS = math.sqrt(2.0)
# Coverage below this is rounding noise (1e-4 of a 5 cm cell is 0.25 mm²).
NOISE = 1e-4
SMALL_PIECE_CELLS = 2.0  # a thin piece within a circle this wide (a post, a chair leg) gets the one cell holding most of it
TILE_CELLS = 1024
_MITRE_LIMIT = 10.0  # the opening that finds thin parts keeps corners down to 11.5 degrees sharp


@dataclass(frozen=True)
class CellLayout:
    """Where the cells of a grid lie in world XY.

    Cell (row, col) spans columns [col, col + 1) and rows [row, row + 1) of the continuous cell coordinates
    u = (x - origin_x) / resolution and v = (y - origin_y) / resolution, or v = (top_y - y) / resolution
    when row 0 is the top row (image order, as map_server's PGM and ifc2ogm's frame).
    """

    origin_x: float  # world x of the left edge of column 0
    origin_y: float  # world y of the lower edge of the grid (row 0 when not row0_at_top)
    resolution: float
    width: int
    height: int
    row0_at_top: bool = False

    def to_cell_coords(self, xy):
        xy = np.asarray(xy, dtype=np.float64)
        u = (xy[..., 0] - self.origin_x) / self.resolution
        if self.row0_at_top:
            v = (self.origin_y + self.height * self.resolution - xy[..., 1]) / self.resolution
        else:
            v = (xy[..., 1] - self.origin_y) / self.resolution
        return np.stack([u, v], axis=-1)


@dataclass
class CellBlock:
    """Values over the cells [row0, row0 + rows) x [col0, col0 + cols) of a grid (may reach past its border)."""

    row0: int
    col0: int
    cells: np.ndarray

    def full(self, height, width):
        """The block on a zero grid of the given size, clipped at its border."""
        out = np.zeros((height, width), self.cells.dtype)
        target, mine = self._overlap(out)
        if target is not None:
            target[...] = mine
        return out

    def paint_into(self, target):
        """Sets the target's cells where the block is set (boolean OR), clipping at the target's border."""
        region, mine = self._overlap(target)
        if region is not None:
            region |= mine

    def _overlap(self, target):
        """The views of the target and of the block onto the cells they share (None, None if none)."""
        height, width = target.shape
        r0, c0 = max(self.row0, 0), max(self.col0, 0)
        r1, c1 = min(self.row0 + self.cells.shape[0], height), min(self.col0 + self.cells.shape[1], width)
        if r0 >= r1 or c0 >= c1:
            return None, None
        return target[r0:r1, c0:c1], self.cells[r0 - self.row0 : r1 - self.row0, c0 - self.col0 : c1 - self.col0]


def _oriented_edges(geometry, layout):
    """Edges (E, 2, 2) in cell coordinates, each ring oriented so that its polygon's area counts positive."""
    polygons = [g for g in shapely.get_parts(geometry) if isinstance(g, shapely.Polygon) and not g.is_empty]
    edges = []
    for polygon in polygons:
        for k, ring in enumerate([polygon.exterior, *polygon.interiors]):
            uv = layout.to_cell_coords(np.asarray(ring.coords)[:, :2])
            if len(uv) < 4:
                continue
            ring_edges = np.stack([uv[:-1], uv[1:]], axis=1)
            # Shoelace in (u, v): the accumulation below counts a ring that is clockwise there positive.
            area2 = np.sum(ring_edges[:, 0, 0] * ring_edges[:, 1, 1] - ring_edges[:, 1, 0] * ring_edges[:, 0, 1])
            clockwise = area2 < 0
            if clockwise != (k == 0):  # exterior clockwise, holes counter-clockwise
                ring_edges = ring_edges[:, ::-1]
            edges.append(ring_edges)
    return np.concatenate(edges) if edges else np.empty((0, 2, 2))


def _exact_coverage(edges, row0, col0, rows, cols):
    """Area fraction of every cell of the window covered by the oriented rings (exact, signed-area sums).

    Each edge is split where it crosses a cell border. A piece inside cell (r, c) rising by dv contributes
    dv * (1 - mean u within the cell) to that cell (the part of the cell right of it) and dv to every cell
    right of it in the row (a running sum over columns); closed rings cancel beyond their right side.
    """
    area = np.zeros(rows * (cols + 1))
    cover = np.zeros(rows * (cols + 1))
    if len(edges):
        p0 = edges[:, 0] - (col0, row0)
        p1 = edges[:, 1] - (col0, row0)
        d = p1 - p0
        keep = d[:, 1] != 0.0  # horizontal edges add nothing
        p0, p1, d = p0[keep], p1[keep], d[keep]
        n_edges = len(p0)
        ts = [np.zeros(n_edges), np.ones(n_edges)]
        ids = [np.arange(n_edges), np.arange(n_edges)]
        for axis in (0, 1):
            lo = np.floor(np.minimum(p0[:, axis], p1[:, axis]))
            hi = np.floor(np.maximum(p0[:, axis], p1[:, axis]))
            count = (hi - lo).astype(np.int64)
            if count.sum() == 0:
                continue
            edge = np.repeat(np.arange(n_edges), count)
            first = np.repeat(np.cumsum(count) - count, count)
            k = lo[edge] + 1 + (np.arange(len(edge)) - first)
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (k - p0[edge, axis]) / d[edge, axis]
            ts.append(np.clip(t, 0.0, 1.0))
            ids.append(edge)
        t = np.concatenate(ts)
        edge = np.concatenate(ids)
        order = np.lexsort((t, edge))
        t, edge = t[order], edge[order]
        same = edge[1:] == edge[:-1]
        ta, tb, e = t[:-1][same], t[1:][same], edge[:-1][same]
        a = p0[e] + ta[:, None] * d[e]
        b = p0[e] + tb[:, None] * d[e]
        mid = (a + b) / 2
        c = np.floor(mid[:, 0]).astype(np.int64)
        r = np.floor(mid[:, 1]).astype(np.int64)
        # Pieces above, below or right of the window change none of its cells; left of it, all of their row.
        keep = (r >= 0) & (r < rows) & (c < cols)
        c, r, a, b = c[keep], r[keep], a[keep], b[keep]
        dv = b[:, 1] - a[:, 1]
        fu = np.clip((a[:, 0] + b[:, 0]) / 2 - c, 0.0, 1.0)
        inside = c >= 0
        stride = cols + 1
        area += np.bincount(r[inside] * stride + c[inside], dv[inside] * (1.0 - fu[inside]), rows * stride)
        cover += np.bincount(r * stride + np.maximum(c + 1, 0), dv, rows * stride)
    coverage = area.reshape(rows, cols + 1) + np.cumsum(cover.reshape(rows, cols + 1), axis=1)
    return coverage[:, :cols]


def _window(geometry, layout, margin=2):
    """The cells the geometry's bounds touch, plus a margin (unclipped: blocks may reach past the grid)."""
    x0, y0, x1, y1 = shapely.bounds(geometry)
    uv = layout.to_cell_coords(np.array([[x0, y0], [x1, y1]]))
    col0 = int(math.floor(uv[:, 0].min())) - margin
    row0 = int(math.floor(uv[:, 1].min())) - margin
    col1 = int(math.floor(uv[:, 0].max())) + 1 + margin
    row1 = int(math.floor(uv[:, 1].max())) + 1 + margin
    return row0, col0, row1 - row0, col1 - col0


def _clip_to_cells(geometry, layout, row0, col0, rows, cols, margin=2):
    """The geometry over the cells [row0, row0 + rows) x [col0, col0 + cols) plus a margin of cells: what
    lies further out cannot change them."""
    corners = np.array([[col0 - margin, row0 - margin], [col0 + cols + margin, row0 + rows + margin]], float)
    x = layout.origin_x + corners[:, 0] * layout.resolution
    if layout.row0_at_top:
        y = layout.origin_y + (layout.height - corners[:, 1]) * layout.resolution
    else:
        y = layout.origin_y + corners[:, 1] * layout.resolution
    return shapely.clip_by_rect(geometry, x.min(), y.min(), x.max(), y.max())


def _grid_window(geometry, layout):
    """The geometry's window clipped to the grid, and the geometry clipped to it; None when it misses."""
    row0, col0, rows, cols = _window(geometry, layout)
    r0, c0 = max(row0, 0), max(col0, 0)
    r1, c1 = min(row0 + rows, layout.height), min(col0 + cols, layout.width)
    if r0 >= r1 or c0 >= c1:
        return None, None
    window = (r0, c0, r1 - r0, c1 - c0)
    return window, _clip_to_cells(geometry, layout, *window)


def coverage(geometry, layout):
    """CellBlock of the area fraction (0..1) of each grid cell the (multi)polygon covers, over its bounds."""
    window, geometry = _grid_window(geometry, layout) if not geometry.is_empty else (None, None)
    if window is None or geometry.is_empty:
        return CellBlock(0, 0, np.zeros((0, 0)))
    return CellBlock(window[0], window[1], _exact_coverage(_oriented_edges(geometry, layout), *window))


def thin_parts(geometry, width):
    """What a morphological opening of the given width (metres) removes: the parts narrower than it.

    Mitred offsets keep the corners of wider parts, so only thin parts (and the tips of very sharp
    corners) are left.
    """
    half = width / 2
    opened = shapely.buffer(
        shapely.buffer(geometry, -half, join_style="mitre", mitre_limit=_MITRE_LIMIT),
        half,
        join_style="mitre",
        mitre_limit=_MITRE_LIMIT,
    )
    return shapely.difference(geometry, opened)


def _chord_midpoints(edges, axis):
    """Midpoints of the chords the polygon edges cut on the grid lines u = k + 0.5 (axis 0) or v = k + 0.5
    (axis 1): an array of (k, position along the line)."""
    a, b = edges[:, 0], edges[:, 1]
    lo = np.minimum(a[:, axis], b[:, axis])
    hi = np.maximum(a[:, axis], b[:, axis])
    first = np.ceil(lo - 0.5).astype(np.int64)  # half-open [lo, hi): a vertex on a line is counted once
    last = np.ceil(hi - 0.5).astype(np.int64) - 1
    count = np.clip(last - first + 1, 0, None)
    if count.sum() == 0:
        return np.empty((0, 2))
    edge = np.repeat(np.arange(len(edges)), count)
    k = first[edge] + (np.arange(len(edge)) - np.repeat(np.cumsum(count) - count, count))
    t = (k + 0.5 - a[edge, axis]) / (b[edge, axis] - a[edge, axis])
    position = a[edge, 1 - axis] + t * (b[edge, 1 - axis] - a[edge, 1 - axis])
    order = np.lexsort((position, k))
    k, position = k[order], position[order]
    # Along each line the crossings alternate in, out, in, out (closed rings): pair them.
    middle = (position[0::2] + position[1::2]) / 2
    return np.stack([k[0::2], middle], axis=1)


def centre_line_cells(thin, layout, row0, col0, rows, cols):
    """Cells of thin parts' centre lines: the cell holding the midpoint of each chord a column's or a row's
    centre line cuts through a thin part. The midpoint of any chord across a straight band lies on its
    centre line, so a band gets a cell in every column it crosses (every row, where steep), and every such
    cell lies on the centre line."""
    edges = _oriented_edges(thin, layout) - (col0, row0)
    cells = np.zeros((rows, cols), bool)
    for axis in (0, 1):
        points = _chord_midpoints(edges, axis)
        if not len(points):
            continue
        line, along = points[:, 0].astype(np.int64), np.floor(points[:, 1]).astype(np.int64)
        c, r = (line, along) if axis == 0 else (along, line)
        inside = (r >= 0) & (r < rows) & (c >= 0) & (c < cols)
        cells[r[inside], c[inside]] = True
    return cells


def _thin_cells(thin, layout, row0, col0, rows, cols):
    """Centre-line cells of the thin parts: one cell (the most covered) for a small piece, the centre line
    of the others."""
    pieces = shapely.get_parts(thin)
    pieces = pieces[shapely.area(pieces) > NOISE * layout.resolution**2]
    cells = np.zeros((rows, cols), bool)
    if not len(pieces):
        return cells
    small = 2 * shapely.minimum_bounding_radius(pieces) < SMALL_PIECE_CELLS * layout.resolution
    for piece in pieces[small]:
        block = coverage(piece, layout)
        if block.cells.size:
            r, c = np.unravel_index(np.argmax(block.cells), block.cells.shape)
            r, c = block.row0 + r - row0, block.col0 + c - col0
            if 0 <= r < rows and 0 <= c < cols:
                cells[r, c] = True
    if (~small).any():
        cells |= centre_line_cells(shapely.multipolygons(pieces[~small]), layout, row0, col0, rows, cols)
    return cells


def occupied_cells(geometry, layout):
    """CellBlock (bool) of the grid cells the rule occupies: coverage >= 0.5 or on a thin part's centre line.

    The coverage is summed in tiles of at most TILE_CELLS x TILE_CELLS, so a large map needs no more memory
    than its boolean layer.
    """
    window, geometry = _grid_window(geometry, layout) if not geometry.is_empty else (None, None)
    if window is None or geometry.is_empty:
        return CellBlock(0, 0, np.zeros((0, 0), bool))
    row0, col0, rows, cols = window
    cells = np.zeros((rows, cols), bool)
    for r in range(0, rows, TILE_CELLS):
        for c in range(0, cols, TILE_CELLS):
            tile = (row0 + r, col0 + c, min(TILE_CELLS, rows - r), min(TILE_CELLS, cols - c))
            part = geometry if rows <= TILE_CELLS and cols <= TILE_CELLS else _clip_to_cells(geometry, layout, *tile)
            if part.is_empty:
                continue
            covered = _exact_coverage(_oriented_edges(part, layout), *tile)
            cells[r : r + tile[2], c : c + tile[3]] = covered >= MIN_COVERAGE - 1e-9
    thin = thin_parts(geometry, THIN_WIDTH_CELLS * layout.resolution)
    if not thin.is_empty:
        cells |= _thin_cells(thin, layout, row0, col0, rows, cols)
    return CellBlock(row0, col0, cells)


def describe(resolution):
    """The rule and its parameters at a resolution, as recorded beside a map (ifc2ogm's sidecar)."""
    return {
        "rule": RULE,
        "min_coverage": MIN_COVERAGE,
        "thin_width_m": round(THIN_WIDTH_CELLS * resolution, 6),
        "thin_parts": "centre line (a piece within a circle %g cells wide: its most covered cell)" % SMALL_PIECE_CELLS,
    }


def occupied_mask(geometry, layout):
    """Full-grid boolean mask of occupied_cells."""
    return occupied_cells(geometry, layout).full(layout.height, layout.width)
