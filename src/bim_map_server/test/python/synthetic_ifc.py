"""A small two-storey IFC4 building made with ifcopenshell.api, with its ground truth as constants.

Plan (metres, both storeys): an outer rectangle x 0..12, y 0..8 whose east side is a semicircular wall
(centre (12, 4), radius 4); two rooms in the west (B south, A north) and a corridor/hall around them.
Walls are 0.2 m thick, centred on the lines below. Doors: an exterior one in the west wall and one
from room B to the corridor; room A opens to the corridor through a doorway without door; a tall
window in the north wall reaches below the cut, a high window in the south wall does not.
Storey 1 (elevation 0) has a free-standing column in the hall; storey 2 (elevation 3) has a floor
slab tilted 5 degrees (rising towards +x) and a pedestal standing on it that only a cut following
the slope meets.
"""
import math

import numpy as np

THICKNESS = 0.2
HALF = THICKNESS / 2
STOREYS = (("Ground Floor", 0.0, 3.0), ("Ramp Floor", 3.0, 3.5))  # name, elevation, wall height
RAMP_DEG = 5.0
ARC_CENTER = (12.0, 4.0)
ARC_RADIUS = 4.0
SLAB_THICKNESS = 0.2

# Wall footprints as axis-aligned boxes (xmin, ymin, xmax, ymax); the curved wall is separate.
WALLS = {
    "south": (-HALF, -HALF, 12.0, HALF),
    "north": (-HALF, 8.0 - HALF, 12.0, 8.0 + HALF),
    "west": (-HALF, -HALF, HALF, 8.0 + HALF),
    "room_b_north": (HALF, 3.0 - HALF, 6.0 + HALF, 3.0 + HALF),
    "room_a_south": (HALF, 5.0 - HALF, 6.0 + HALF, 5.0 + HALF),
    "room_b_east": (6.0 - HALF, HALF, 6.0 + HALF, 3.0 - HALF),
    "room_a_east": (6.0 - HALF, 5.0 + HALF, 6.0 + HALF, 8.0 - HALF),
}
# (name, host wall, xmin, ymin, xmax, ymax, z from floor, z to) of openings; a door/window fills
# the openings that have a filling class.
OPENINGS = (
    ("entrance", "west", -0.2, 3.5, 0.2, 4.5, 0.0, 2.1, "IfcDoor"),
    ("room B door", "room_b_north", 2.0, 2.8, 3.0, 3.2, 0.0, 2.1, "IfcDoor"),
    ("room A doorway", "room_a_south", 2.0, 4.8, 3.0, 5.2, 0.0, 2.1, None),
    ("tall window", "north", 1.5, 7.8, 3.5, 8.2, 0.2, 2.2, "IfcWindow"),
    ("high window", "south", 2.0, -0.2, 4.0, 0.2, 1.0, 2.2, "IfcWindow"),
)
HALL_COLUMN = (9.0, 5.5, 9.3, 5.8)  # storey 1 only
PEDESTAL = (14.0, 3.8, 14.4, 4.2)  # storey 2 only, on the ramp, 0.6 m tall
PEDESTAL_HEIGHT = 0.6
SPACES = {
    "A": ("Room A", [(HALF, 5.0 + HALF), (6.0 - HALF, 5.0 + HALF), (6.0 - HALF, 8.0 - HALF), (HALF, 8.0 - HALF)]),
    "B": ("Room B", [(HALF, HALF), (6.0 - HALF, HALF), (6.0 - HALF, 3.0 - HALF), (HALF, 3.0 - HALF)]),
}


def ramp_top_z(x, elevation=3.0):
    """Top of the tilted slab of storey 2 above world x (it is hinged at x = 0)."""
    return elevation + x * math.tan(math.radians(RAMP_DEG))


def _corridor_outline():
    inner = ARC_RADIUS - HALF
    arc = [
        (ARC_CENTER[0] + inner * math.cos(a), ARC_CENTER[1] + inner * math.sin(a))
        for a in np.linspace(-math.pi / 2, math.pi / 2, 25)
    ]
    return [(HALF, 3.0 + HALF), (6.0 + HALF, 3.0 + HALF), (6.0 + HALF, HALF)] + arc + [
        (6.0 + HALF, 8.0 - HALF),
        (6.0 + HALF, 5.0 - HALF),
        (HALF, 5.0 - HALF),
    ]


# The one IFC writer of the project (also behind the bench's generated offices).
from bim_map_server.ifc_builder import IfcBuilder as _Builder  # noqa: E402
from bim_map_server.ifc_builder import translation as _translation  # noqa: E402


def _curved_wall_curve(builder):
    """Annulus half (angles -90..90 degrees) as an IfcIndexedPolyCurve with two true arcs."""
    cx, cy = ARC_CENTER
    outer, inner = ARC_RADIUS + HALF, ARC_RADIUS - HALF
    points = [
        (cx, cy - outer), (cx + outer, cy), (cx, cy + outer),
        (cx, cy + inner), (cx + inner, cy), (cx, cy - inner),
    ]
    f = builder.f
    segments = [
        f.createIfcArcIndex((1, 2, 3)),
        f.createIfcLineIndex((3, 4)),
        f.createIfcArcIndex((4, 5, 6)),
        f.createIfcLineIndex((6, 1)),
    ]
    return builder.point_list_curve(points, segments)


def build_synthetic_building(path):
    """Writes the building to `path` (IFC4, metres) and returns the path."""
    import ifcopenshell.api.feature

    b = _Builder()
    slab_rect = (-0.2, -0.2, 16.5, 8.2)
    for index, (name, elevation, wall_height) in enumerate(STOREYS):
        storey = b.storey(name, elevation)
        top = elevation + wall_height
        walls = {
            key: b.box("IfcWall", f"{key} {index + 1}", storey, rect, elevation, top) for key, rect in WALLS.items()
        }
        b.element(
            "IfcWall", f"curved {index + 1}", storey,
            b.extrusion(_curved_wall_curve(b), 0.0, wall_height), _translation(0, 0, elevation),
        )
        for name_, host, xmin, ymin, xmax, ymax, z0, z1, filling in OPENINGS:
            opening = b.box("IfcOpeningElement", name_, None, (xmin, ymin, xmax, ymax), elevation + z0, elevation + z1)
            b.api.feature.add_feature(b.f, feature=opening, element=walls[host])
            if filling is None:
                continue
            # The leaf or pane: 6 cm thick in the middle of the wall, spanning the opening.
            if xmax - xmin < ymax - ymin:
                mid = (xmin + xmax) / 2
                rect = (mid - 0.03, ymin, mid + 0.03, ymax)
            else:
                mid = (ymin + ymax) / 2
                rect = (xmin, mid - 0.03, xmax, mid + 0.03)
            filler = b.box(filling, name_, storey, rect, elevation + z0, elevation + z1)
            b.api.feature.add_filling(b.f, opening=opening, element=filler)
        for key, (long_name, outline) in list(SPACES.items()) + [("C", ("Corridor", _corridor_outline()))]:
            b.element(
                "IfcSpace", f"{key}{index + 1}", storey,
                b.extrusion(b.polygon_curve(outline), 0.0, wall_height - 0.1), _translation(0, 0, elevation),
            ).LongName = long_name
        if index == 0:
            b.box("IfcSlab", "base slab", storey, slab_rect, -SLAB_THICKNESS, 0.0, predefined_type="BASESLAB")
            b.box("IfcColumn", "hall column", storey, HALL_COLUMN, 0.0, top)
        else:
            # Hinged at x = 0 on the storey elevation; its top face is the local XY plane.
            angle = math.radians(RAMP_DEG)
            tilt = np.eye(4)
            tilt[:3, 0] = (math.cos(angle), 0.0, math.sin(angle))
            tilt[:3, 2] = (-math.sin(angle), 0.0, math.cos(angle))
            tilt[:3, 3] = (0.0, 0.0, elevation)
            xmin, ymin, xmax, ymax = slab_rect
            outline = b.polygon_curve([(xmin, ymin), (xmax, ymin), (xmax, ymax), (xmin, ymax)])
            b.element(
                "IfcSlab", "ramp slab", storey, b.extrusion(outline, -SLAB_THICKNESS, SLAB_THICKNESS), tilt,
                predefined_type="FLOOR",
            )
            x_low = PEDESTAL[0]
            b.box("IfcColumn", "pedestal", storey, PEDESTAL, ramp_top_z(x_low) - 0.05, ramp_top_z(x_low) + PEDESTAL_HEIGHT)
    b.f.write(str(path))
    return path


def build_model_without_walls(path):
    """A storey holding only a slab: valid IFC, but nothing that bounds a room."""
    b = _Builder()
    storey = b.storey("Only Slab", 0.0)
    b.box("IfcSlab", "slab", storey, (0.0, 0.0, 4.0, 4.0), -0.2, 0.0, predefined_type="FLOOR")
    b.f.write(str(path))
    return path


def build_model_without_storeys(path):
    """Walls contained directly in the building: no IfcBuildingStorey to make a map of."""
    b = _Builder()
    for key, rect in WALLS.items():
        wall = b.box("IfcWall", key, None, rect, 0.0, 3.0)
        b.api.spatial.assign_container(b.f, products=[wall], relating_structure=b.building)
    b.f.write(str(path))
    return path


def build_model_with_absurd_storey(path, elevation):
    """A one-room ground floor plus an empty storey at `elevation` m: a units or typing error in the
    model (3000 entered for 3.0 m) that would make an empty map far above or below the building."""
    b = _Builder()
    ground = b.storey("Ground Floor", 0.0)
    for key, rect in WALLS.items():
        b.box("IfcWall", key, ground, rect, 0.0, 3.0)
    b.storey("Typo Floor", elevation)
    b.f.write(str(path))
    return path


# A gallery of free-standing walls, panes and railings on one storey, to check where the cut's faces land on
# the grid: (kind, IFC class, thickness m, angle deg, centre x, centre y, length m). Each row of the gallery
# varies the sub-cell offset of the centre line (the map frame's grid lies on multiples of 0.05 m).
GALLERY_LENGTH = 2.0
GALLERY_HEIGHT = 2.5


def gallery_elements():
    elements = []
    y = 0.0
    for thickness in (0.115, 0.24, 0.365):
        for angle in (0.0, 17.0):
            offsets = np.arange(20) * 0.0025 + 0.0011 if angle == 0.0 else np.arange(5) * 0.0101 + 0.0013
            for k, offset in enumerate(offsets):
                elements.append(("wall", "IfcWall", thickness, angle, 3.0 * k, y + offset, GALLERY_LENGTH))
            y += 1.5
    for kind, ifc_class, thickness in (("glass", "IfcPlate", 0.02), ("railing", "IfcRailing", 0.05)):
        for angle in (0.0, 17.0, 45.0, 73.0):
            for k, offset in enumerate((0.0011, 0.0137, 0.0253, 0.0389)):
                elements.append((kind, ifc_class, thickness, angle, 3.0 * k, y + offset, GALLERY_LENGTH))
            y += 2.5
    return elements


def gallery_rectangle(thickness, angle, cx, cy, length):
    """Corners of one gallery element's footprint, counter-clockwise."""
    a = math.radians(angle)
    along, across = np.array([math.cos(a), math.sin(a)]), np.array([-math.sin(a), math.cos(a)])
    half_l, half_t = length / 2 * along, thickness / 2 * across
    centre = np.array([cx, cy])
    return [tuple(centre + s * half_l + t * half_t) for s, t in ((-1, -1), (1, -1), (1, 1), (-1, 1))]


def build_wall_gallery(path):
    """Writes the gallery (IFC4, metres, one storey at elevation 0) and returns the path."""
    b = _Builder()
    storey = b.storey("Gallery", 0.0)
    for index, (kind, ifc_class, thickness, angle, cx, cy, length) in enumerate(gallery_elements()):
        curve = b.polygon_curve(gallery_rectangle(thickness, angle, cx, cy, length))
        b.element(ifc_class, f"{kind} {index}", storey, b.extrusion(curve, 0.0, GALLERY_HEIGHT), _translation(0, 0, 0))
    b.f.write(str(path))
    return path
