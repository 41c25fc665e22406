"""Doors, windows and spaces of a storey: their outlines in the map frame and their names."""
from dataclasses import dataclass
from typing import List, Optional

import numpy as np
import shapely
from shapely.geometry import MultiPoint, Polygon

from bim_map_server.ifc2ogm.section import cut_mesh

SEMANTIC_TYPES = ("IfcDoor", "IfcWindow", "IfcSpace")


@dataclass
class SemanticElement:
    """A named element drawn on the map: its XY polygon and centroid in metres."""

    guid: str
    name: Optional[str]
    long_name: Optional[str]
    ifc_type: str  # IfcDoor, IfcWindow or IfcSpace
    polygon: Polygon

    def centroid(self):
        c = self.polygon.centroid
        return (float(c.x), float(c.y))

    def to_json(self):
        ring = np.asarray(self.polygon.exterior.coords)[:-1]
        return {
            "guid": self.guid,
            "name": self.name,
            "long_name": self.long_name,
            "type": self.ifc_type,
            "centroid": [round(v, 4) for v in self.centroid()],
            "polygon": [[round(float(x), 4), round(float(y), 4)] for x, y in ring],
        }


def semantic_kind(element):
    """IfcDoor, IfcWindow or IfcSpace when the element is one (subtypes included), else None."""
    return next((name for name in SEMANTIC_TYPES if element.is_a(name)), None)


def convex_footprint(mesh) -> Optional[Polygon]:
    """Convex hull of the mesh projected onto XY, or None when it has no area."""
    hull = MultiPoint(mesh.vertices[:, :2]).convex_hull
    return hull if isinstance(hull, Polygon) and hull.area > 1e-8 else None


def projected_footprint(vertices, triangles):
    """What a mesh covers seen from above (concave parts and curves kept), as a (multi)polygon."""
    corners = vertices[triangles][:, :, :2]
    polygons = shapely.polygons(corners)
    return shapely.union_all(polygons[shapely.area(polygons) > 1e-10])


def _largest(geometry) -> Optional[Polygon]:
    polygons = [g for g in getattr(geometry, "geoms", [geometry]) if isinstance(g, Polygon) and g.area > 1e-6]
    return max(polygons, key=lambda p: p.area) if polygons else None


def space_outline(mesh, plane) -> Optional[Polygon]:
    """The space's outline at the cut; its projected footprint when the plane misses it."""
    segments = cut_mesh(mesh.vertices, mesh.triangles, plane)
    if len(segments):
        lines = shapely.union_all(shapely.linestrings(segments))  # nodes the unordered segments
        faces = shapely.polygonize(list(getattr(lines, "geoms", [lines])))
        outline = _largest(shapely.make_valid(faces)) if not faces.is_empty else None
        if outline is not None:
            return shapely.Polygon(outline.exterior)
    outline = _largest(projected_footprint(mesh.vertices, mesh.triangles))
    return shapely.Polygon(outline.exterior) if outline is not None else None


def semantic_element(mesh, plane, long_name=None) -> Optional[SemanticElement]:
    kind = mesh.semantic_kind
    polygon = space_outline(mesh, plane) if kind == "IfcSpace" else convex_footprint(mesh)
    if polygon is None:
        return None
    return SemanticElement(mesh.guid, mesh.name, long_name, kind, polygon)


def cut_passes_through(mesh, plane):
    """Whether the section plane meets the element's height range above its footprint centre."""
    x, y = mesh.xy_center
    return mesh.zmin <= float(plane.z_at(x, y)) <= mesh.zmax


def belongs_to_storey(mesh, storey, plane, known_storeys):
    """Spatial containment decides when present; otherwise the storey whose cut passes through it."""
    if mesh.storey_entity_id in known_storeys:
        return mesh.storey_entity_id == storey.entity_id
    return cut_passes_through(mesh, plane)


def storey_semantics(meshes, storey, plane, known_storeys, long_names) -> List[SemanticElement]:
    """Doors, windows and spaces of one storey, in a stable order (type, then name)."""
    found = []
    for mesh in meshes:
        if mesh.semantic_kind is None or not belongs_to_storey(mesh, storey, plane, known_storeys):
            continue
        element = semantic_element(mesh, plane, long_names.get(mesh.entity_id))
        if element is not None:
            found.append(element)
    found.sort(key=lambda e: (e.ifc_type, e.name or "", e.guid))
    return found
