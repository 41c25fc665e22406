"""Find each storey's main floor slab and the section plane that follows it when it is inclined."""
import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from bim_map_server.ifc2ogm.section import SectionPlane

# Slab types that are floors; ROOF slabs (and slabs aggregated into an IfcRoof) are never floors, so the
# FZK attic cut stays level although its roof slabs are inclined.
FLOOR_SLAB_TYPES = {None, "FLOOR", "BASESLAB", "LANDING", "NOTDEFINED", "USERDEFINED"}
UPWARD_MIN_NZ = math.cos(math.radians(45.0))  # steeper faces are sides, not walking surfaces
FLOOR_SEARCH_M = 0.5  # a floor slab's top surface comes within this of the storey elevation


@dataclass(frozen=True)
class FloorSurface:
    """The upward-facing surface of a slab: its area-weighted normal, centroid, extent and area."""

    guid: str
    normal: np.ndarray
    centroid: np.ndarray
    zmin: float
    zmax: float
    area_xy: float

    @property
    def inclination_deg(self):
        return math.degrees(math.acos(min(1.0, float(self.normal[2]))))


@dataclass(frozen=True)
class StoreyCut:
    """The section plane of one storey and how its tilt was chosen."""

    plane: SectionPlane
    inclination_deg: float
    source: str  # "flat", "auto" or "manual"
    floor_guid: Optional[str]


def is_floor_slab(element):
    if not element.is_a("IfcSlab"):
        return False
    if getattr(element, "PredefinedType", None) not in FLOOR_SLAB_TYPES:
        return False
    import ifcopenshell.util.element as util

    parent = util.get_aggregate(element)
    return not (parent is not None and parent.is_a("IfcRoof"))


def floor_surface(mesh) -> Optional[FloorSurface]:
    v, t = mesh.vertices, mesh.triangles
    cross = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
    doubled_area = np.linalg.norm(cross, axis=1)
    valid = doubled_area > 1e-12
    nz = np.zeros(len(t))
    nz[valid] = cross[valid, 2] / doubled_area[valid]
    up = valid & (nz > UPWARD_MIN_NZ)
    if not up.any():
        return None
    weighted = cross[up].sum(axis=0)  # area-weighted normal, up to a factor 2
    normal = weighted / np.linalg.norm(weighted)
    weights = doubled_area[up]
    centroid = (v[t[up]].mean(axis=1) * weights[:, None]).sum(axis=0) / weights.sum()
    top_z = v[t[up]][:, :, 2]
    return FloorSurface(
        mesh.guid, normal, centroid, float(top_z.min()), float(top_z.max()), float(cross[up, 2].sum() / 2)
    )


def main_floor(surfaces, elevation) -> Optional[FloorSurface]:
    """The largest floor surface reaching the storey elevation."""
    near = [
        s for s in surfaces if s.zmin <= elevation + FLOOR_SEARCH_M and s.zmax >= elevation - FLOOR_SEARCH_M
    ]
    return max(near, key=lambda s: s.area_xy) if near else None


def manual_normal(deg_about_x, deg_about_y):
    """Floor normal after rotating the vertical by the angle about world X, then about world Y."""
    ax, ay = math.radians(deg_about_x), math.radians(deg_about_y)
    return np.array([math.cos(ax) * math.sin(ay), -math.sin(ax), math.cos(ax) * math.cos(ay)])


def storey_cut(elevation, height, floor, manual, auto, min_inclination_deg, model_center_xy):
    """Chooses the section plane: level at elevation + height unless the floor is inclined.

    An inclined plane passes through the floor surface raised by `height` along the vertical, so the
    cut stays at robot height over the whole ramp.
    """
    if manual is not None:
        normal = manual_normal(*manual)
        if floor is not None:
            pivot = floor.centroid + np.array([0.0, 0.0, height])
        else:
            pivot = np.array([model_center_xy[0], model_center_xy[1], elevation + height])
        inclination = math.degrees(math.acos(min(1.0, normal[2])))
        return StoreyCut(SectionPlane(tuple(pivot), tuple(normal)), inclination, "manual", floor and floor.guid)
    if auto and floor is not None and floor.inclination_deg >= min_inclination_deg:
        pivot = floor.centroid + np.array([0.0, 0.0, height])
        return StoreyCut(
            SectionPlane(tuple(pivot), tuple(floor.normal)), floor.inclination_deg, "auto", floor.guid
        )
    center = model_center_xy
    return StoreyCut(
        SectionPlane.horizontal(elevation + height, center[0], center[1]), 0.0, "flat", floor and floor.guid
    )
