"""ifc2ogm on a synthetic building whose walls, doors and ramp are known exactly (synthetic_ifc.py)."""
import math
import os

import numpy as np
import pytest
import yaml

import synthetic_ifc as truth
from ifc2ogm_outputs import FREE, OCCUPIED, UNKNOWN, load_maps, read_pgm, run_ifc2ogm

MODEL = "synthetic"
PEDESTAL_CENTER = ((truth.PEDESTAL[0] + truth.PEDESTAL[2]) / 2, (truth.PEDESTAL[1] + truth.PEDESTAL[3]) / 2)
COLUMN_CENTER = ((truth.HALL_COLUMN[0] + truth.HALL_COLUMN[2]) / 2, (truth.HALL_COLUMN[1] + truth.HALL_COLUMN[3]) / 2)
SLAB_STRIP = (4.5, 1.5)  # where a level cut at 3.3 m passes through the 5 degree ramp slab


@pytest.fixture(scope="module")
def converted(synthetic_ifc, tmp_path_factory):
    out = tmp_path_factory.mktemp("synthetic_maps")
    run = run_ifc2ogm(synthetic_ifc, "--out", out, "--quiet")
    assert run.code == 0, run.stderr
    index, maps = load_maps(out, MODEL)
    return out, run, index, maps


@pytest.fixture(scope="module")
def ground(converted):
    return converted[3][0]


@pytest.fixture(scope="module")
def ramp(converted):
    return converted[3][1]


def occupied_runs(storey, start, direction, length, step=0.005):
    """Occupied stretches [(from, to)] along a line, as distances from `start`."""
    start, direction = np.asarray(start, float), np.asarray(direction, float)
    direction = direction / np.linalg.norm(direction)
    distances = np.arange(0.0, length, step)
    flags = [storey.at(*(start + d * direction)) == OCCUPIED for d in distances]
    runs, begin = [], None
    for d, flag in zip(distances, flags):
        if flag and begin is None:
            begin = d
        if not flag and begin is not None:
            runs.append((begin, d - step))
            begin = None
    if begin is not None:
        runs.append((begin, distances[-1]))
    return runs


def assert_wall_between(storey, start, direction, length, near_face, far_face):
    """The only occupied stretch on the line spans the wall's faces, each to within half a cell."""
    runs = occupied_runs(storey, start, direction, length)
    assert len(runs) == 1, f"expected one wall crossing from {start} along {direction}, got {runs}"
    (begin, end), tolerance = runs[0], storey.resolution / 2 + 0.005
    assert abs(begin - near_face) <= tolerance, (begin, near_face)
    assert abs(end - far_face) <= tolerance, (end, far_face)


STRAIGHT_FACES = [
    # (start, direction, length, near face, far face) measured from start
    ((-0.6, 1.5), (1, 0), 1.2, 0.5, 0.7),  # west wall, room B
    ((-0.6, 6.5), (1, 0), 1.2, 0.5, 0.7),  # west wall, room A
    ((1.0, -0.6), (0, 1), 1.2, 0.5, 0.7),  # south wall
    ((9.0, -0.6), (0, 1), 1.2, 0.5, 0.7),  # south wall of the hall
    ((9.0, 7.4), (0, 1), 1.2, 0.5, 0.7),  # north wall of the hall
    ((4.5, 2.5), (0, 1), 1.0, 0.4, 0.6),  # room B / corridor wall
    ((5.5, 1.5), (1, 0), 1.0, 0.4, 0.6),  # room B east wall
    ((5.5, 6.5), (1, 0), 1.0, 0.4, 0.6),  # room A east wall
]


@pytest.mark.parametrize("storey_index", [0, 1])
@pytest.mark.parametrize("start,direction,length,near,far", STRAIGHT_FACES)
def test_straight_wall_faces_land_within_half_a_cell(converted, storey_index, start, direction, length, near, far):
    assert_wall_between(converted[3][storey_index], start, direction, length, near, far)


@pytest.mark.parametrize("storey_index", [0, 1])
@pytest.mark.parametrize("angle_deg", [-75, -50, -20, 0, 15, 40, 70])
def test_curved_wall_faces_land_within_half_a_cell_diagonal(converted, storey_index, angle_deg):
    angle = math.radians(angle_deg)
    direction = (math.cos(angle), math.sin(angle))
    inner = truth.ARC_RADIUS - truth.HALF
    start = (truth.ARC_CENTER[0] + (inner - 0.5) * direction[0], truth.ARC_CENTER[1] + (inner - 0.5) * direction[1])
    # Along an oblique ray a cell's corner can reach half a diagonal beyond the face through its centre.
    storey = converted[3][storey_index]
    runs = occupied_runs(storey, start, direction, 1.2)
    assert len(runs) == 1, runs
    tolerance = storey.resolution * math.sqrt(2) / 2 + 0.005
    assert abs(runs[0][0] - 0.5) <= tolerance, runs
    assert abs(runs[0][1] - (0.5 + truth.THICKNESS)) <= tolerance, runs


@pytest.mark.parametrize("storey_index", [0, 1])
def test_door_openings_and_doorway_are_free(converted, storey_index):
    storey = converted[3][storey_index]
    assert storey.at(0.0, 4.0) == FREE  # exterior door in the west wall
    assert storey.at(2.5, 3.0) == FREE  # room B door
    assert storey.at(2.5, 5.0) == FREE  # doorway to room A without a door
    assert storey.at(1.0, 3.0) == OCCUPIED  # the same wall beside the door


@pytest.mark.parametrize("storey_index", [0, 1])
def test_outside_is_unknown_and_inside_free(converted, storey_index):
    storey = converted[3][storey_index]
    for x, y in [(-0.6, 4.0), (-0.6, 1.0), (8.0, -0.6), (8.0, 8.6), (16.6, 4.0), (15.5, 0.5), (15.5, 7.5)]:
        assert storey.at(x, y) == UNKNOWN, (x, y)
    for x, y in [(3.0, 1.5), (3.0, 6.5), (3.0, 4.0), (9.0, 2.0), (14.0, 2.0), (15.5, 4.0)]:
        assert storey.at(x, y) == FREE, (x, y)
    grid = storey.grid
    border = np.concatenate([grid[0], grid[-1], grid[:, 0], grid[:, -1]])
    assert np.all(border == UNKNOWN)
    assert set(np.unique(grid)) == {FREE, OCCUPIED, UNKNOWN}


@pytest.mark.parametrize("storey_index", [0, 1])
def test_windows_close_the_envelope_but_not_the_wall_below_a_high_sill(converted, storey_index):
    storey = converted[3][storey_index]
    assert storey.at(2.5, 8.6) == UNKNOWN  # beyond the tall window: no leak to the outside
    assert storey.at(2.5, 7.5) == FREE
    assert storey.at(3.0, 0.0) == OCCUPIED  # the high window's sill wall is solid at the cut


def test_free_area_matches_the_floor_plan(ground):
    rooms = 2 * (5.8 * 2.8)
    hall = 6.0 * 1.8 + 5.9 * 7.8 + math.pi * 3.9**2 / 2  # corridor strip, hall, half disc
    openings = 3 * 0.2 * 1.0 + 0.2 * 2.0  # door openings, doorway and the tall window's wall gap
    expected = rooms + hall + openings - 0.3 * 0.3  # minus the hall column
    assert ground.area(FREE) == pytest.approx(expected, rel=0.04)


def test_column_is_an_occupied_blob_in_free_space(ground, ramp):
    x, y = COLUMN_CENTER
    assert ground.at(x, y) == OCCUPIED
    for dx, dy in [(0.3, 0), (-0.3, 0), (0, 0.3), (0, -0.3)]:
        assert ground.at(x + dx, y + dy) == FREE
    assert ramp.at(x, y) == FREE  # the column stands on the ground floor only


def test_storeys_share_one_frame(converted):
    out, _, index, maps = converted
    assert [m["name"] for m in index["storeys"]] == ["Ground Floor", "Ramp Floor"]
    assert [m["elevation"] for m in index["storeys"]] == [0.0, 3.0]
    for storey in maps:
        assert storey.meta["origin"] == index["origin"]
        assert storey.meta["resolution"] == index["resolution"] == 0.05
        assert storey.grid.shape == (index["height"], index["width"])
        assert storey.sidecar["map"]["origin"] == index["origin"]
        assert [storey.sidecar["map"]["width"], storey.sidecar["map"]["height"]] == [index["width"], index["height"]]
    # The frame is the union of the storeys' content plus 1 m padding, its cell boundaries on the grid's phase
    # (the sub-cell offset that puts the walls' faces on them, the same for every storey).
    x0, y0, _ = index["origin"]
    assert -1.2 <= x0 <= -1.1 + 1e-9 and -1.2 <= y0 <= -1.1 + 1e-9
    phase = maps[0].sidecar["raster"]["grid_phase_m"]
    assert all(m.sidecar["raster"]["grid_phase_m"] == phase for m in maps)
    for v, p in zip((x0, y0), phase):
        assert abs((v - p) / 0.05 - round((v - p) / 0.05)) < 1e-4


def test_map_yaml_is_map_server_format(converted):
    out, _, index, maps = converted
    for storey in maps:
        assert list(storey.meta) == [
            "image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh", "mode"
        ]
        assert storey.meta["image"] == storey.yaml_path.with_suffix(".pgm").name
        assert storey.meta["mode"] == "trinary" and storey.meta["negate"] == 0
        assert (storey.meta["occupied_thresh"], storey.meta["free_thresh"]) == (0.65, 0.196)
        assert (out / storey.yaml_path.with_suffix(".png").name).stat().st_size > 10_000
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [f"{MODEL}.storeys.yaml"]
        + [f"{MODEL}_{sid}.{ext}" for sid in ("Ground_Floor", "Ramp_Floor") for ext in ("pgm", "yaml", "png", "json")]
    )


def test_ramp_inclination_is_detected_and_recorded(ground, ramp):
    cut = ramp.sidecar["cut"]
    assert cut["inclination_source"] == "auto"
    assert cut["inclination_deg"] == pytest.approx(truth.RAMP_DEG, abs=0.5)
    tilt = math.radians(truth.RAMP_DEG)
    assert cut["plane_normal"] == pytest.approx([-math.sin(tilt), 0.0, math.cos(tilt)], abs=0.01)
    # The plane is the ramp's top raised by the cut height.
    px, _, pz = cut["plane_point"]
    assert pz == pytest.approx(truth.ramp_top_z(px) + 0.3, abs=0.01)
    assert ground.sidecar["cut"]["inclination_source"] == "flat"
    assert ground.sidecar["cut"]["inclination_deg"] == 0.0
    assert ground.sidecar["cut"]["plane_point"][2] == pytest.approx(0.3)


def test_cut_follows_the_ramp(ramp):
    assert ramp.at(*PEDESTAL_CENTER) == OCCUPIED  # only the tilted cut reaches the pedestal
    assert ramp.at(*SLAB_STRIP) == FREE  # and it stays above the ramp slab


def test_level_cut_misses_what_the_tilted_cut_meets(synthetic_ifc, tmp_path):
    run = run_ifc2ogm(synthetic_ifc, "--out", tmp_path, "--quiet", "--no-incline")
    assert run.code == 0, run.stderr
    _, maps = load_maps(tmp_path, MODEL)
    level = maps[1]
    assert level.sidecar["cut"]["inclination_source"] == "flat"
    assert level.at(*PEDESTAL_CENTER) != OCCUPIED
    assert level.at(*SLAB_STRIP) == OCCUPIED  # a level cut slices through the ramp slab


def test_manual_inclination_overrides_detection_and_storey_selection_keeps_the_frame(
    synthetic_ifc, tmp_path, converted
):
    run = run_ifc2ogm(
        synthetic_ifc, "--out", tmp_path, "--quiet", "--storey", "Ramp_Floor", "--incline", "Ramp Floor=0,-5"
    )
    assert run.code == 0, run.stderr
    index, maps = load_maps(tmp_path, MODEL)
    assert [s["id"] for s in index["storeys"]] == ["Ramp_Floor"]
    assert (index["origin"], index["width"], index["height"]) == (
        converted[2]["origin"], converted[2]["width"], converted[2]["height"]
    )
    cut = maps[0].sidecar["cut"]
    assert cut["inclination_source"] == "manual"
    assert cut["inclination_deg"] == pytest.approx(5.0, abs=1e-6)
    assert maps[0].at(*PEDESTAL_CENTER) == OCCUPIED
    assert not (tmp_path / f"{MODEL}_Ground_Floor.pgm").exists()


def test_sidecar_lists_doors_windows_and_spaces_of_its_storey(ground, ramp, synthetic_ifc):
    side = ground.sidecar
    assert side["model"] == MODEL and side["schema"] == "IFC4"
    assert side["ifc"] == os.path.abspath(synthetic_ifc)
    assert side["storey"]["name"] == "Ground Floor" and side["storey"]["id"] == "Ground_Floor"
    assert side["storey"]["elevation"] == 0.0 and len(side["storey"]["guid"]) == 22
    assert sorted(d["name"] for d in side["doors"]) == ["entrance", "room B door"]
    assert sorted(w["name"] for w in side["windows"]) == ["high window", "tall window"]
    assert sorted((s["name"], s["long_name"]) for s in side["spaces"]) == [
        ("A1", "Room A"), ("B1", "Room B"), ("C1", "Corridor")
    ]
    assert sorted(s["name"] for s in ramp.sidecar["spaces"]) == ["A2", "B2", "C2"]
    entrance = next(d for d in side["doors"] if d["name"] == "entrance")
    assert entrance["type"] == "IfcDoor" and entrance["long_name"] is None
    assert entrance["centroid"] == pytest.approx([0.0, 4.0], abs=0.01)
    xs, ys = zip(*entrance["polygon"])
    assert (min(xs), max(xs), min(ys), max(ys)) == pytest.approx((-0.03, 0.03, 3.5, 4.5), abs=0.01)
    room_b = next(s for s in side["spaces"] if s["name"] == "B1")
    assert room_b["centroid"] == pytest.approx([3.0, 1.5], abs=0.01)
    xs, ys = zip(*room_b["polygon"])
    assert (min(xs), max(xs), min(ys), max(ys)) == pytest.approx((0.1, 5.9, 0.1, 2.9), abs=0.01)
    assert side["stats"]["elements_cut"] >= 9  # 8 walls and the column
    assert side["stats"]["free_area_m2"] == pytest.approx(ground.area(FREE))
    assert "IfcSpace" in side["excluded_entities"] and "IfcDoor" in side["excluded_entities"]
    raster = side["raster"]
    assert (raster["rule"], raster["min_coverage"], raster["section_height_m"]) == ("area coverage", 0.5, 0.3)
    assert raster["thin_width_m"] == pytest.approx(0.05 * math.sqrt(2), abs=1e-6)


def test_storey_index_points_at_the_files(converted, synthetic_ifc):
    out, run, index, maps = converted
    text = (out / f"{MODEL}.storeys.yaml").read_text()
    assert yaml.safe_load(text) == index
    assert index["model"] == MODEL and index["frame_id"] == "map" and index["cut_height"] == 0.3
    assert index["ifc"] == os.path.abspath(synthetic_ifc) and index["schema"] == "IFC4"
    for entry in index["storeys"]:
        for key in ("map", "semantics", "preview"):
            assert (out / entry[key]).is_file()
    read_pgm(out / maps[0].meta["image"])
    # The closing report names every storey with its files.
    assert "Ground Floor" in run.stdout and str(out / f"{MODEL}_Ramp_Floor.png") in run.stdout


def test_exclude_replaces_the_default_list(synthetic_ifc, tmp_path):
    """Without IfcDoor in the list the closed door leaves are structure; the rest stays excluded."""
    run = run_ifc2ogm(synthetic_ifc, "--out", tmp_path, "--quiet", "--exclude", "IfcSpace", "IfcWindow", "IfcOpeningElement")
    assert run.code == 0, run.stderr
    _, maps = load_maps(tmp_path, MODEL)
    ground = maps[0]
    assert ground.sidecar["excluded_entities"] == ["IfcSpace", "IfcWindow", "IfcOpeningElement"]
    assert ground.at(0.0, 4.0) == OCCUPIED  # the entrance door leaf
    assert ground.at(2.5, 3.0) == OCCUPIED  # room B's door leaf
    assert ground.at(2.5, 5.0) == FREE  # the doorway has no leaf
    assert ground.at(3.0, 1.5) == FREE  # room B is still a room
    assert [d["name"] for d in ground.sidecar["doors"]] == ["entrance", "room B door"]


def test_exclude_matches_subtypes_of_a_supertype(synthetic_ifc, tmp_path):
    run = run_ifc2ogm(
        synthetic_ifc, "--out", tmp_path, "--quiet",
        "--exclude", "IfcSpace", "IfcDoor", "IfcWindow", "IfcFeatureElement", "IfcColumn", "IfcNoSuchThing",
    )
    assert run.code == 0, run.stderr
    assert "--exclude IfcNoSuchThing: no such entity in IFC4" in run.stderr
    _, maps = load_maps(tmp_path, MODEL)
    assert maps[0].at(*COLUMN_CENTER) == FREE  # IfcColumn excluded
    assert maps[0].at(2.5, 3.0) == FREE  # IfcFeatureElement covers IfcOpeningElement
    assert maps[1].at(*PEDESTAL_CENTER) == FREE


def test_excluding_every_wall_is_an_error(synthetic_ifc, tmp_path):
    run = run_ifc2ogm(synthetic_ifc, "--out", tmp_path / "maps", "--exclude", "IfcBuildingElement")
    assert run.code == 2
    assert "no wall geometry" in run.stderr and "synthetic.ifc" in run.stderr
    assert not (tmp_path / "maps").exists()


def _square_outline(half):
    corners = np.array([(-half, -half), (half, -half), (half, half), (-half, half)])
    return np.stack([corners, np.roll(corners, -1, axis=0)], axis=1)


def test_ring_shaped_section_keeps_its_hole_whatever_the_segment_order():
    """A wall running all around a room as one element must not fill the room."""
    from bim_map_server.ifc2ogm.frame import MapFrame
    from bim_map_server.ifc2ogm.raster import layer_cells
    from bim_map_server.ifc2ogm.section import section_geometry

    segments = np.concatenate([_square_outline(2.0), _square_outline(1.5)])
    segments = segments[np.random.default_rng(7).permutation(len(segments))]
    segments[::2] = segments[::2, ::-1]  # flip some segments' direction too
    geometry = section_geometry(segments)
    assert geometry.area == pytest.approx(4.0**2 - 3.0**2)
    frame = MapFrame.around(-2.0, -2.0, 2.0, 2.0, 0.05, 0.5)
    layer = layer_cells(frame, [geometry])
    assert not layer[frame.cell_of(0.0, 0.0)]
    assert not layer[frame.cell_of(1.2, 0.3)]
    assert layer[frame.cell_of(1.75, 0.3)] and layer[frame.cell_of(-0.3, -1.75)]
    assert not layer[frame.cell_of(2.2, 0.0)]
    # The faces lie on cell borders here: exactly the ring's cells.
    assert np.count_nonzero(layer) * 0.05**2 == pytest.approx(4.0**2 - 3.0**2)


def test_small_gaps_in_an_outline_are_closed():
    """A wall mesh missing a triangle cuts to an outline with a gap: still a solid wall."""
    from bim_map_server.ifc2ogm.section import section_geometry

    outline = _square_outline(0.5)
    outline[0, 1] = (0.48, -0.5)  # a 2 cm gap in the south side
    split = np.array([[(-0.5, 0.5), (0.0, 0.5 + 1e-9)], [(0.0, 0.5 - 1e-9), (0.5, 0.5)]])  # rounding apart
    segments = np.concatenate([outline[[0, 1, 3]], split])
    assert section_geometry(segments).area == pytest.approx(1.0, abs=0.02 * 0.001)


def test_open_outline_keeps_its_cells():
    """An open mesh's cut (a wall's outline with a side missing) encloses nothing but keeps its line."""
    from bim_map_server.ifc2ogm.frame import MapFrame
    from bim_map_server.ifc2ogm.raster import layer_cells
    from bim_map_server.ifc2ogm.section import section_geometry

    outline = _square_outline(1.0)[:3]  # three sides of a square
    frame = MapFrame.around(-1.0, -1.0, 1.0, 1.0, 0.05, 0.5)
    layer = layer_cells(frame, [section_geometry(outline)])
    assert not layer[frame.cell_of(0.0, 0.0)]
    # The sides lie on cell borders: one of the two cells beside each is kept, all along it.
    for t in np.linspace(-0.99, 0.99, 60):
        for (x, y), (dx, dy) in [((t, -1.0), (0, 0.01)), ((1.0, t), (0.01, 0)), ((t, 1.0), (0, 0.01))]:
            assert layer[frame.cell_of(x - dx, y - dy)] or layer[frame.cell_of(x + dx, y + dy)], (x, y)
    assert np.count_nonzero(layer) <= 3 * 2.0 / 0.05 + 2


def test_cut_of_a_box_is_its_outline_at_the_plane():
    from bim_map_server.ifc2ogm.section import SectionPlane, cut_mesh

    corners = np.array([(x, y, z) for z in (0.0, 2.0) for y in (0.0, 1.0) for x in (0.0, 3.0)])
    faces = np.array([
        (0, 2, 1), (1, 2, 3), (4, 5, 6), (5, 7, 6), (0, 1, 4), (1, 5, 4),
        (2, 6, 3), (3, 6, 7), (0, 4, 2), (2, 4, 6), (1, 3, 5), (3, 7, 5),
    ])
    segments = cut_mesh(corners, faces, SectionPlane.horizontal(0.3))
    assert len(segments) == 8  # two triangles per side face
    points = segments.reshape(-1, 2)
    assert points.min(axis=0) == pytest.approx([0.0, 0.0]) and points.max(axis=0) == pytest.approx([3.0, 1.0])
    assert len(cut_mesh(corners, faces, SectionPlane.horizontal(2.5))) == 0
    tilted = SectionPlane((0.0, 0.0, 0.5), (-math.sin(0.2), 0.0, math.cos(0.2)))
    z_hits = [tilted.z_at(x, y) for x, y in cut_mesh(corners, faces, tilted).reshape(-1, 2)]
    assert min(z_hits) == pytest.approx(0.5) and max(z_hits) == pytest.approx(0.5 + 3.0 * math.tan(0.2))
