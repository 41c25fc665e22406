"""The grid's sub-cell phase (ifc2ogm/frame.grid_phase): faces of a building drawn on a centimetre grid share
few offsets from multiples of the resolution, so a grid started at a multiple can put all of them 1-2 cm off the
same way (a whole map shifted by up to half a cell). The phase puts the cell boundaries where the faces are."""
import math

import numpy as np
import pytest

import synthetic_ifc as truth
from bim_map_server.ifc2ogm.frame import MapFrame, grid_phase
from ifc2ogm_outputs import OCCUPIED, load_maps, run_ifc2ogm

RES = 0.05


def _wrapped(v, res=RES):
    return (v + res / 2) % res - res / 2


def test_the_phase_is_where_the_faces_are():
    # Faces along y at x = 0.0175 + k * 0.05 (and some at other offsets, shorter); faces along x at 0.031.
    segs = [((0.0175 + 0.05 * k, 0.0), (0.0175 + 0.05 * k, 3.0)) for k in range(5)]
    segs += [((0.005, 0.0), (0.005, 0.5))]
    segs += [((0.0, 0.031 + 0.05 * k), (4.0, 0.031 + 0.05 * k)) for k in range(3)]
    px, py = grid_phase(np.array(segs), RES)
    assert abs(_wrapped(px - 0.0175)) < 0.002, px
    assert abs(_wrapped(py - 0.031)) < 1e-6, py


def test_turned_faces_do_not_count_and_no_faces_give_no_phase():
    a = math.radians(17)
    segs = np.array([((0.0, 0.0), (math.cos(a), math.sin(a)))])
    assert grid_phase(segs, RES) == (0.0, 0.0)
    assert grid_phase(np.zeros((0, 2, 2)), RES) == (0.0, 0.0)


def test_the_frame_holds_the_bounds_with_its_boundaries_on_the_phase():
    f = MapFrame.around(1.234, -2.5, 7.9, 3.3, RES, 1.0, (0.0175, 0.031))
    assert f.origin_x <= 1.234 - 1.0 and f.origin_y <= -2.5 - 1.0
    assert f.origin_x + f.width * RES >= 7.9 + 1.0 and f.origin_y + f.height * RES >= 3.3 + 1.0
    assert abs(_wrapped(f.origin_x - 0.0175)) < 1e-9 and abs(_wrapped(f.origin_y - 0.031)) < 1e-9
    assert f.origin_x > 1.234 - 1.0 - RES and f.origin_y > -2.5 - 1.0 - RES


def _room(path, x0, y0, x1, y1, t):
    """A closed room of walls `t` thick whose inner faces are at x0, x1, y0, y1."""
    b = truth._Builder()
    storey = b.storey("Room", 0.0)
    b.box("IfcSlab", "slab", storey, (x0 - t, y0 - t, x1 + t, y1 + t), -0.2, 0.0, predefined_type="FLOOR")
    for i, rect in enumerate([(x0 - t, y0 - t, x1 + t, y0), (x0 - t, y1, x1 + t, y1 + t),
                              (x0 - t, y0, x0, y1), (x1, y0, x1 + t, y1)]):
        b.box("IfcWall", f"wall {i}", storey, rect, 0.0, 2.5)
    b.f.write(str(path))
    return path


@pytest.mark.parametrize("align", [True, False])
def test_a_room_whose_faces_are_off_the_cell_lattice_gets_its_faces_on_cell_boundaries(tmp_path, align):
    # Inner faces 1.7 cm past multiples of 5 cm, walls 0.24 m thick: the outer faces 1.7 cm off too.
    path = _room(tmp_path / "room.ifc", 0.017, 0.017, 4.017, 3.017, 0.24)
    args = ["--out", tmp_path / "maps", "--quiet"] + ([] if align else ["--no-grid-align"])
    run = run_ifc2ogm(path, *args)
    assert run.code == 0, run.stderr
    storey = load_maps(tmp_path / "maps", "room")[1][0]
    x0, y0, _ = storey.meta["origin"]
    phase = storey.sidecar["raster"]["grid_phase_m"]
    assert phase == pytest.approx([x0 % RES, y0 % RES], abs=1e-6)
    # The inner faces: the occupied cells of the wall at x < 0.017 end where the room begins.
    rows, cols = storey.grid.shape
    mid_row = rows // 2  # a row through the room's middle
    occ = np.flatnonzero(storey.grid[mid_row] == OCCUPIED)
    edges = x0 + np.array([occ[np.flatnonzero(np.diff(occ) > 1)[0]] + 1, occ[np.flatnonzero(np.diff(occ) > 1)[0] + 1]]) * RES
    error = np.abs(edges - np.array([0.017, 4.017]))
    if align:
        assert error.max() < 1e-6, edges
    else:
        assert error.max() == pytest.approx(0.017, abs=1e-6), edges
