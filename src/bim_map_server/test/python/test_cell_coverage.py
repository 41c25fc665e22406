"""The project's one rasterization rule (bim_map_server.cell_coverage) on shapely geometry: exact coverage,
faces within half a cell, thin bands and small pieces kept, the same cells in tiles and in either row order."""
import math

import numpy as np
import pytest
import shapely
from scipy import ndimage
from shapely import affinity

from bim_map_server import cell_coverage
from bim_map_server.cell_coverage import CellLayout, coverage, occupied_mask

RES = 0.05


def _band(width, angle, centre, length=1.5):
    band = shapely.box(-length / 2, -width / 2, length / 2, width / 2)
    return affinity.translate(affinity.rotate(band, angle, origin=(0, 0)), *centre)


def _cell_boxes(block, layout):
    """World boxes of the block's cells."""
    rows, cols = block.cells.shape
    boxes = []
    for r in range(block.row0, block.row0 + rows):
        for c in range(block.col0, block.col0 + cols):
            x0 = layout.origin_x + c * layout.resolution
            if layout.row0_at_top:
                y1 = layout.origin_y + (layout.height - r) * layout.resolution
                y0 = y1 - layout.resolution
            else:
                y0 = layout.origin_y + r * layout.resolution
            boxes.append(shapely.box(x0, y0, x0 + layout.resolution, y0 + layout.resolution))
    return np.array(boxes).reshape(rows, cols)


@pytest.mark.parametrize("row0_at_top", [False, True])
def test_coverage_is_the_exact_area_of_each_cell(row0_at_top):
    layout = CellLayout(-0.5, -0.5, RES, 40, 40, row0_at_top)
    rng = np.random.default_rng(4)
    ring = shapely.Point(0.4, 0.5).buffer(0.45).difference(shapely.Point(0.43, 0.52).buffer(0.2))
    blob = shapely.make_valid(shapely.Polygon(rng.uniform(-0.4, 1.3, (9, 2)))).buffer(0)
    geometry = shapely.union_all([ring, blob, _band(0.013, 31.0, (0.5, 0.2))])
    block = coverage(geometry, layout)
    exact = shapely.area(shapely.intersection(geometry, _cell_boxes(block, layout))) / RES**2
    assert np.abs(block.cells - exact).max() < 1e-9
    assert block.cells.sum() * RES**2 == pytest.approx(shapely.area(shapely.clip_by_rect(geometry, -0.5, -0.5, 1.5, 1.5)))


@pytest.mark.parametrize("angle", [0.0, 17.0, 45.0, 62.0])
def test_a_straight_face_keeps_the_cells_whose_centres_it_covers(angle):
    """Away from corners, at least half a cell is covered exactly when its centre is: each face lies
    within half a cell of the cells' border along the grid."""
    layout = CellLayout(-1.0, -1.0, RES, 40, 40)
    rng = np.random.default_rng(int(angle))
    for _ in range(5):
        wall = _band(0.24, angle, rng.uniform(-0.05, 0.05, 2), length=4.0)
        mask = occupied_mask(wall, layout)
        xs = layout.origin_x + (np.arange(40) + 0.5) * RES
        centres = shapely.points(*np.meshgrid(xs, xs))  # row 0 at the lowest y
        inside = shapely.contains(wall, centres)
        assert np.array_equal(mask, inside)


@pytest.mark.parametrize("width", [0.002, 0.02, 0.05, 0.07])
def test_a_thin_band_keeps_one_connected_line_along_its_centre(width):
    layout = CellLayout(-1.0, -1.0, RES, 40, 40)
    rng = np.random.default_rng(11)
    for angle in np.arange(0.0, 180.0, 7.5):
        centre = rng.uniform(-0.05, 0.05, 2)
        band = _band(width, angle, centre)
        mask = occupied_mask(band, layout)
        _, parts = ndimage.label(mask, structure=np.ones((3, 3)))
        assert parts == 1, (width, angle)
        rows, cols = np.nonzero(mask)
        x = layout.origin_x + (cols + 0.5) * RES - centre[0]
        y = layout.origin_y + (rows + 0.5) * RES - centre[1]
        a = math.radians(angle)
        across = np.abs(-x * math.sin(a) + y * math.cos(a))
        along = np.abs(x * math.cos(a) + y * math.sin(a))
        # Away from its ends every cell holds a point of the centre line (or, for a band over a cell wide,
        # has its centre in the band).
        middle = along < 1.5 / 2 - RES
        assert across[middle].max() <= max(width / 2, RES * math.sqrt(2) / 2) + 1e-9, (width, angle)
        # Its area and a line of cells along it, not a fattened line (the centre line crosses at most
        # sqrt(2) cells per cell of length).
        assert len(rows) <= band.area / RES**2 + 1.5 * 1.5 / RES, (width, angle)


def test_a_small_piece_gets_the_one_cell_holding_most_of_it():
    layout = CellLayout(-0.5, -0.5, RES, 20, 20)
    for size, angle, centre in [(0.01, 0.0, (0.0, 0.0)), (0.03, 30.0, (0.05, 0.05)), (0.06, 45.0, (0.0, 0.0))]:
        post = affinity.rotate(shapely.box(-size / 2, -size / 2, size / 2, size / 2), angle, origin=(0, 0))
        post = affinity.translate(post, *centre)
        mask = occupied_mask(post, layout)
        assert mask.sum() == 1, (size, angle)
        block = coverage(post, layout)
        full = block.full(20, 20)
        assert full[mask][0] == pytest.approx(full.max())


def test_tiles_and_row_order_give_the_same_cells(monkeypatch):
    geometry = shapely.union_all([
        _band(0.24, 17.0, (1.0, 0.8), length=3.0), _band(0.02, 80.0, (0.4, 1.0)),
        shapely.Point(1.5, 1.5).buffer(0.6).difference(shapely.Point(1.5, 1.5).buffer(0.55)),
        shapely.box(-1.0, -1.0, 0.05, 4.0),  # reaches past the grid's border
    ])
    up = CellLayout(0.0, 0.0, RES, 70, 60)
    down = CellLayout(0.0, 0.0, RES, 70, 60, row0_at_top=True)
    whole = occupied_mask(geometry, up)
    assert np.array_equal(occupied_mask(geometry, down)[::-1], whole)
    monkeypatch.setattr(cell_coverage, "TILE_CELLS", 23)
    assert np.array_equal(occupied_mask(geometry, up), whole)
    assert whole[:, 0].all() and not whole[45:, 1].any()  # the box's edge x = 0.05 lies on a cell border


def test_geometry_off_the_grid_gives_no_cells():
    layout = CellLayout(0.0, 0.0, RES, 10, 10)
    assert not occupied_mask(shapely.box(5.0, 5.0, 6.0, 6.0), layout).any()
    assert not occupied_mask(shapely.Polygon(), layout).any()
