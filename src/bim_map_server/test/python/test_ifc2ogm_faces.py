"""Where the cut's faces land on the grid: walls within half a cell of the IFC, thin panes and railings kept.

The gallery (synthetic_ifc.build_wall_gallery) holds free-standing walls of 0.115 / 0.24 / 0.365 m, level and
turned by 17 degrees, a 0.02 m glass pane (IfcPlate) and a 0.05 m railing at four angles, each at several
sub-cell offsets of its centre line. The checks run on the map ifc2ogm writes for it.
"""
import math

import numpy as np
import pytest
from scipy import ndimage

import synthetic_ifc as truth
from ifc2ogm_outputs import OCCUPIED, load_maps, run_ifc2ogm

ENDS_M = 0.2  # faces are checked away from the element's ends (its end caps and corners)


@pytest.fixture(scope="module")
def gallery(tmp_path_factory):
    out = tmp_path_factory.mktemp("gallery")
    path = truth.build_wall_gallery(out / "gallery.ifc")
    run = run_ifc2ogm(path, "--out", out / "maps", "--quiet")
    assert run.code == 0, run.stderr
    return load_maps(out / "maps", "gallery")[1][0]


def _cell_centres(storey):
    x0, y0, _ = storey.meta["origin"]
    res = storey.resolution
    rows, cols = storey.grid.shape
    xs = x0 + (np.arange(cols) + 0.5) * res
    ys = y0 + (rows - np.arange(rows) - 0.5) * res  # row 0 is the top
    return xs, ys


def _near(storey, element, margin):
    """Occupied cells within `margin` of the element's footprint, and their centres' (along, across)."""
    _, _, thickness, angle, cx, cy, length = element
    xs, ys = _cell_centres(storey)
    a = math.radians(angle)
    gx, gy = np.meshgrid(xs - cx, ys - cy)
    along = gx * math.cos(a) + gy * math.sin(a)
    across = -gx * math.sin(a) + gy * math.cos(a)
    near = (np.abs(along) <= length / 2 + margin) & (np.abs(across) <= thickness / 2 + margin)
    return near & (storey.grid == OCCUPIED), along, across


def _runs_across(storey, element):
    """For each grid line (column, or row for a steep element) crossing the element away from its ends:
    the occupied stretch on it as (first, last) cell edges, and the faces it crosses, in metres along it."""
    kind, _, thickness, angle, cx, cy, length = element
    occupied, _, _ = _near(storey, element, 0.3)
    xs, ys = _cell_centres(storey)
    res = storey.resolution
    a = math.radians(angle)
    steep = abs(math.sin(a)) > abs(math.cos(a))
    half_width = thickness / 2 / (abs(math.sin(a)) if steep else abs(math.cos(a)))
    runs = []
    for line in range(occupied.shape[0] if steep else occupied.shape[1]):
        if steep:  # where the centre line crosses this row, and how far along the element that is
            centre = cx + (ys[line] - cy) / math.tan(a)
            reach, cells, positions = (ys[line] - cy) / math.sin(a), occupied[line, :], xs
        else:
            centre = cy + (xs[line] - cx) * math.tan(a)
            reach, cells, positions = (xs[line] - cx) / math.cos(a), occupied[:, line], ys
        if abs(reach) > length / 2 - ENDS_M:
            continue
        faces = (centre - half_width, centre + half_width)
        hits = positions[cells]
        if not len(hits):
            runs.append((None, faces))
            continue
        runs.append(((hits.min() - res / 2, hits.max() + res / 2, len(hits)), faces))
    return runs


WALLS = [e for e in truth.gallery_elements() if e[0] == "wall"]
THIN = [e for e in truth.gallery_elements() if e[0] != "wall"]


@pytest.mark.parametrize("thickness", [0.115, 0.24, 0.365])
@pytest.mark.parametrize("angle", [0.0, 17.0])
def test_wall_faces_lie_within_half_a_cell(gallery, thickness, angle):
    res = gallery.resolution
    for element in [w for w in WALLS if (w[2], w[3]) == (thickness, angle)]:
        runs = _runs_across(gallery, element)
        assert len(runs) >= 20
        for run, (low_face, high_face) in runs:
            assert run is not None, element
            low, high, count = run
            assert count == round((high - low) / res), (element, run)  # one unbroken stretch
            assert abs(low - low_face) <= res / 2 + 1e-6, (element, low, low_face)
            assert abs(high - high_face) <= res / 2 + 1e-6, (element, high, high_face)


@pytest.mark.parametrize("thickness", [0.115, 0.24, 0.365])
@pytest.mark.parametrize("angle", [0.0, 17.0])
def test_wall_cell_count_matches_its_area(gallery, thickness, angle):
    """Within one cell per metre of wall of the exact area: for each turned wall (the faces' rounding
    varies along it), and on average over the level walls' 20 offsets (a level face rounds the same way
    all along; averaged over offsets it must neither grow nor shrink)."""
    cell = gallery.resolution**2
    errors = []
    for element in [w for w in WALLS if (w[2], w[3]) == (thickness, angle)]:
        occupied, _, _ = _near(gallery, element, 0.3)
        errors.append((np.count_nonzero(occupied) - thickness * truth.GALLERY_LENGTH / cell) / truth.GALLERY_LENGTH)
    if angle == 0.0:
        assert abs(np.mean(errors)) <= 1.0, errors
    else:
        assert np.max(np.abs(errors)) <= 1.0 + 1e-9, errors  # up to rounding


@pytest.mark.parametrize("kind", ["glass", "railing"])
@pytest.mark.parametrize("angle", [0.0, 17.0, 45.0, 73.0])
def test_thin_elements_keep_a_continuous_line_of_cells(gallery, kind, angle):
    res = gallery.resolution
    for element in [e for e in THIN if (e[0], e[3]) == (kind, angle)]:
        occupied, along, across = _near(gallery, element, 2 * res)
        labels, count = ndimage.label(occupied, structure=np.ones((3, 3)))
        assert count == 1, (element, count)
        # From end to end, and close to the centre line.
        reach = along[occupied]
        assert reach.min() <= -truth.GALLERY_LENGTH / 2 + res and reach.max() >= truth.GALLERY_LENGTH / 2 - res
        assert np.abs(across[occupied]).max() <= element[2] / 2 + res * math.sqrt(2) / 2 + 1e-6, element
        for run, _ in _runs_across(gallery, element):
            assert run is not None, element  # every column (row, when steep) it crosses holds a cell
