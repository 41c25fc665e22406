"""ifc2ogm on the bundled real models: storeys, plausible free areas, a closed envelope, semantics.

The area bounds were set by looking at the previews (a few percent around what the maps hold).
"""
import math

import numpy as np
import pytest
import shapely
from scipy import ndimage

from ifc2ogm_outputs import FREE, OCCUPIED, UNKNOWN, load_maps, run_ifc2ogm

# model -> [(storey id, elevation, free area bounds m²)], in elevation order
EXPECTED = {
    "AC20-FZK-Haus": [("Erdgeschoss", 0.0, (95, 108)), ("Dachgeschoss", 2.7, (100, 112))],
    "duplex": [
        ("T_FDN", -1.25, (120, 135)),  # foundation walls around the crawl space
        ("Level_1", 0.0, (122, 138)),
        ("Level_2", 3.1, (117, 132)),
        ("Roof", 6.0, (0, 0)),  # the cut at 6.3 m runs inside the roof slab
    ],
    "crane_hall_v10": [("Level_0", 0.0, (820, 880)), ("Level_1a", 4.0, (815, 875)), ("Level_1", 5.48, (0, 0))],
    "TST": [("Level_1", 1.15, (12, 14)), ("Level_2", 4.7, (0, 0))],
}
_converted = {}


@pytest.fixture(scope="module")
def convert(ifc_dir, tmp_path_factory):
    def run(model):
        if model not in _converted:
            out = tmp_path_factory.mktemp(model)
            result = run_ifc2ogm(ifc_dir / f"{model}.ifc", "--out", out, "--quiet")
            assert result.code == 0, result.stderr
            _converted[model] = (result, *load_maps(out, model))
        return _converted[model]

    return run


def outside_component(grid):
    """Cells connected to the map border without crossing structure."""
    labels, _ = ndimage.label(grid != OCCUPIED)
    border = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    return np.isin(labels, border[border > 0])


@pytest.mark.parametrize("model", sorted(EXPECTED))
def test_every_storey_is_converted_in_elevation_order(convert, model):
    _, index, maps = convert(model)
    expected = EXPECTED[model]
    assert [s["id"] for s in index["storeys"]] == [sid for sid, _, _ in expected]
    assert [s["elevation"] for s in index["storeys"]] == pytest.approx([e for _, e, _ in expected], abs=1e-6)
    shapes = {m.grid.shape for m in maps}
    assert len(shapes) == 1 and {tuple(m.meta["origin"]) for m in maps} == {tuple(index["origin"])}


@pytest.mark.parametrize(
    "model,storey",
    [(m, i) for m, storeys in sorted(EXPECTED.items()) for i in range(len(storeys))],
)
def test_free_area_is_plausible(convert, model, storey):
    _, _, maps = convert(model)
    low, high = EXPECTED[model][storey][2]
    area = maps[storey].area(FREE)
    assert low <= area <= high, f"{model} {EXPECTED[model][storey][0]}: free {area:.1f} m²"
    assert maps[storey].sidecar["stats"]["free_area_m2"] == pytest.approx(area)


@pytest.mark.parametrize(
    "model,storey",
    [(m, i) for m, storeys in sorted(EXPECTED.items()) for i, s in enumerate(storeys) if s[2][1] > 0],
)
def test_envelope_is_closed(convert, model, storey):
    """Unknown surrounds the building, nothing outside its walls is free, and the free space meets the
    outside only in the door and window openings of the envelope."""
    _, _, maps = convert(model)
    storey_map = maps[storey]
    grid = storey_map.grid
    border = np.concatenate([grid[0], grid[-1], grid[:, 0], grid[:, -1]])
    assert np.all(border == UNKNOWN)
    free = grid == FREE
    rows, cols = np.nonzero(grid == OCCUPIED)
    within_walls = np.zeros_like(free)
    within_walls[rows.min() : rows.max() + 1, cols.min() : cols.max() + 1] = True
    assert not np.any(free & ~within_walls), "free cells outside the building's walls"
    outside = outside_component(grid) & ~free
    touching = free & ndimage.binary_dilation(outside)
    assert touching.sum() < 0.01 * free.sum(), f"{touching.sum()} of {free.sum()} free cells touch the outside"
    openings = shapely.union_all(
        [
            shapely.Polygon(e["polygon"]).buffer(0.5)  # the opening spans the wall, the leaf sits in it
            for e in storey_map.sidecar["doors"] + storey_map.sidecar["windows"]
        ]
    )
    x0, y0, _ = storey_map.meta["origin"]
    res = storey_map.resolution
    r, c = np.nonzero(touching)
    centers = shapely.points(x0 + (c + 0.5) * res, y0 + (grid.shape[0] - r - 0.5) * res)
    assert np.all(shapely.contains(openings, centers)), "free space meets the outside away from doors and windows"


def test_fzk_sidecars_name_doors_windows_and_rooms(convert):
    _, _, (ground, attic) = convert("AC20-FZK-Haus")
    side = ground.sidecar
    assert side["schema"] == "IFC4" and side["storey"]["name"] == "Erdgeschoss"
    assert sorted(d["name"] for d in side["doors"]) == [
        "Haustuer", "Innentuer-1", "Innentuer-2", "Innentuer-3", "Terrassentuer"
    ]
    assert len(side["windows"]) == 9
    assert sorted((s["name"], s["long_name"]) for s in side["spaces"]) == [
        ("1", "Flur"), ("2", "Buero"), ("3", "Bad"), ("4", "Schlafzimmer"), ("5", "Wohnen"), ("6", "Küche")
    ]
    assert attic.sidecar["doors"] == [] and len(attic.sidecar["windows"]) == 2
    assert [(s["name"], s["long_name"]) for s in attic.sidecar["spaces"]] == [("7", "Galerie")]
    # Room labels sit in free space on the map.
    for space in side["spaces"]:
        assert ground.at(*space["centroid"]) == FREE, space["long_name"]
    # Every door opening is free where the door stands.
    for door in side["doors"]:
        assert ground.at(*door["centroid"]) == FREE, door["name"]


def test_fzk_attic_cut_stays_level_despite_inclined_roof_slabs(convert):
    _, _, (ground, attic) = convert("AC20-FZK-Haus")
    for storey in (ground, attic):
        assert storey.sidecar["cut"]["inclination_source"] == "flat"
    assert attic.sidecar["cut"]["plane_point"][2] == pytest.approx(3.0)


def test_duplex_storeys_hold_their_rooms(convert):
    _, _, maps = convert("duplex")
    level1, level2 = maps[1], maps[2]
    assert len(level1.sidecar["spaces"]) == 10 and len(level2.sidecar["spaces"]) == 10
    assert sum(len(m.sidecar["doors"]) for m in maps) == 14
    assert sum(len(m.sidecar["windows"]) for m in maps) == 24
    for storey in (level1, level2):
        labels_free = [storey.at(*s["centroid"]) == FREE for s in storey.sidecar["spaces"]]
        assert sum(labels_free) >= 9  # an L-shaped room may have its centroid in a wall


def test_crane_hall_columns_are_occupied_blobs_next_to_free_space(convert, ifc_dir):
    import ifcopenshell
    import ifcopenshell.geom

    _, _, maps = convert("crane_hall_v10")
    model = ifcopenshell.open(str(ifc_dir / "crane_hall_v10.ifc"))
    settings = ifcopenshell.geom.settings()
    settings.set("use-world-coords", True)
    iterator = ifcopenshell.geom.iterator(settings, model, 1, include=model.by_type("IfcColumn"))
    boxes = []
    if iterator.initialize():
        while True:
            v = np.array(iterator.get().geometry.verts).reshape(-1, 3)
            boxes.append((v[:, :2].min(axis=0), v[:, :2].max(axis=0)))
            if not iterator.next():
                break
    assert len(boxes) == 25
    hall_side = 0
    for storey in maps[:2]:
        for lo, hi in boxes:
            center = (lo + hi) / 2
            assert storey.at(*center) == OCCUPIED
            around = [
                storey.at(hi[0] + 0.1, center[1]), storey.at(lo[0] - 0.1, center[1]),
                storey.at(center[0], hi[1] + 0.1), storey.at(center[0], lo[1] - 0.1),
            ]
            hall_side += around.count(FREE) >= 2
    assert hall_side >= 2 * 12  # the south row stands in the hall, free on three sides


def test_tst_curved_wall_cells_follow_its_arc(convert, ifc_dir):
    """TST's east wall is a semicircle (IfcTrimmedCurve axis of radius 1.225 m, 0.3 m thick)."""
    import ifcopenshell
    import ifcopenshell.util.placement as placement

    model = ifcopenshell.open(str(ifc_dir / "TST.ifc"))
    wall = next(
        w for w in model.by_type("IfcWall")
        if any(i.is_a("IfcTrimmedCurve") for r in w.Representation.Representations for i in r.Items)
    )
    axis = next(i for r in wall.Representation.Representations for i in r.Items if i.is_a("IfcTrimmedCurve"))
    world = placement.get_local_placement(wall.ObjectPlacement) @ placement.get_axis2placement(axis.BasisCurve.Position)
    cx, cy = world[0, 3], world[1, 3]
    inner, outer = axis.BasisCurve.Radius - 0.15, axis.BasisCurve.Radius + 0.15
    _, _, maps = convert("TST")
    storey = maps[0]
    res = storey.resolution
    rows, cols = np.nonzero(storey.grid == OCCUPIED)
    x0, y0, _ = storey.meta["origin"]
    xs = x0 + (cols + 0.5) * res
    ys = y0 + (storey.grid.shape[0] - rows - 0.5) * res
    east = xs > cx + 0.1
    radius = np.hypot(xs[east] - cx, ys[east] - cy)
    assert radius.min() >= inner - res and radius.max() <= outer + res
    angles = np.degrees(np.arctan2(ys[east] - cy, xs[east] - cx))
    assert angles.min() < -80 and angles.max() > 80  # the whole half circle
    for angle in range(-80, 81, 10):  # and no gap along it
        a = math.radians(angle)
        radial = [storey.at(cx + r * math.cos(a), cy + r * math.sin(a)) for r in np.linspace(inner, outer, 7)]
        assert all(v == OCCUPIED for v in radial[1:-1]), angle
        assert storey.at(cx + (inner - 0.2) * math.cos(a), cy + (inner - 0.2) * math.sin(a)) == FREE
        assert storey.at(cx + (outer + 0.2) * math.cos(a), cy + (outer + 0.2) * math.sin(a)) == UNKNOWN


def test_storeys_without_enclosed_space_are_reported(convert):
    result, _, maps = convert("crane_hall_v10")
    assert "Level 1: no free space enclosed" in result.stderr
    assert maps[2].area(FREE) == 0.0
