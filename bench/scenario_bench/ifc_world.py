"""The storey as its IFC delivers it, in 3D: every physical element's triangles around the sensor's height
(IfcOpenShell's geometry iterator, through bim_map_server's ifc2ogm loader), what each triangle is made of for
a laser (glass or opaque), and which elements are doors (open unless closed on purpose).

Furniture (IfcFurnishingElement, IfcFurniture), sanitary and other distribution terminals, proxies, stairs,
railings, curtain walls: all of it is there, as a real building would be. Only what a laser cannot see is
left out: spaces, openings, virtual and annotation elements, the site, spatial zones and grids.
"""
from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field

import numpy as np

from .mesh import GLASS, OPAQUE, TriMesh

# Not physical: a laser passes through them.
NON_PHYSICAL = ("IfcSpace", "IfcOpeningElement", "IfcVirtualElement", "IfcAnnotation", "IfcSite", "IfcSpatialZone",
                "IfcGrid", "IfcDistributionPort", "IfcBuilding", "IfcBuildingStorey", "IfcExternalSpatialElement")
FURNITURE = ("IfcFurnishingElement", "IfcFurniture", "IfcSystemFurnitureElement")
GLASS_WORDS = ("glass", "glas", "verglas", "glazing", "vitr", "pane")
GLASS_TRANSPARENCY = 0.25   # a style at least this transparent is glass
BAND = (0.02, 2.2)          # m above the floor: elements reaching into it belong to the storey's world


class IfcWorldError(Exception):
    """The IFC model cannot be made into a 3D world; the message names the file and the problem."""


@dataclass
class IfcStoreyWorld:
    """The storey's elements in 3D (doors apart, so that each can be open or closed)."""
    ifc_path: str
    floor_z: float
    mesh: TriMesh                                    # everything but the doors, labelled "role:IfcClass"
    doors: dict[int, TriMesh] = field(default_factory=dict)   # entity id -> the door's triangles
    element_counts: dict[str, int] = field(default_factory=dict)  # per role: elements reaching the band
    glass_by_role: dict[str, int] = field(default_factory=dict)   # per role: elements with glass
    glass_elements: int = 0                          # elements with glass triangles


def _role(entity) -> str:
    """furniture, door, window; `design` for what ifc2ogm draws into the design map (permanent structure),
    `extra` for the other physical elements it leaves out (coverings, sanitary and other terminals, ...)."""
    from bim_map_server.ifc2ogm import model
    from bim_map_server.ifc2ogm.config import DEFAULT_EXCLUDE

    if any(entity.is_a(t) for t in FURNITURE):
        return "furniture"
    if entity.is_a("IfcDoor"):
        return "door"
    if entity.is_a("IfcWindow"):
        return "window"
    return "extra" if model.is_excluded(entity, DEFAULT_EXCLUDE) else "design"


def _in_curtain_wall(entity) -> bool:
    import ifcopenshell.util.element as util
    parent = util.get_aggregate(entity)
    return parent is not None and parent.is_a("IfcCurtainWall")


def glass_triangles(entity, face_styles, styles, n: int) -> np.ndarray:
    """Which of an element's n triangles are glass: by the style's transparency or name; a window or a
    curtain-wall plate whose styles say nothing is glass as a whole (a pane)."""
    glass = np.zeros(n, bool)
    said = False
    if face_styles is not None and styles:
        is_glass = []
        for name, transparency in styles:
            word = any(w in (name or "").lower() for w in GLASS_WORDS)
            transparent = transparency is not None and transparency >= GLASS_TRANSPARENCY
            said |= transparency is not None and transparency > 0.0 or word
            is_glass.append(word or transparent)
        is_glass = np.asarray(is_glass + [False], bool)  # index -1: no style
        glass = is_glass[np.where(face_styles >= 0, face_styles, len(is_glass) - 1)]
    if not said and (entity.is_a("IfcWindow") or (entity.is_a("IfcPlate") and _in_curtain_wall(entity))):
        glass[:] = True
    # Materials named glass (IfcMaterial, not styles) mark glass partitions and plates.
    if not glass.any() and not entity.is_a("IfcWindow"):
        import ifcopenshell.util.element as util
        try:
            material = util.get_material(entity)
        except Exception:
            material = None
        names = []
        if material is not None:
            for attr in ("Name",):
                names.append(str(getattr(material, attr, "") or ""))
            for layer in getattr(material, "MaterialLayers", None) or []:
                names.append(str(getattr(layer.Material, "Name", "") or ""))
            for constituent in getattr(material, "MaterialConstituents", None) or []:
                names.append(str(getattr(constituent.Material, "Name", "") or ""))
        if names and all(any(w in n.lower() for w in GLASS_WORDS) for n in names if n):
            glass[:] = any(names)
    return glass


def _digest(path: str) -> str:
    h = hashlib.sha1()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _triangulate(ifc_path: str):
    """All physical elements of the model: (entity id, IFC class, role, vertices, triangles, glass mask)."""
    from bim_map_server.ifc2ogm import model
    from bim_map_server.ifc2ogm.errors import InputError
    from bim_map_server.ifc2ogm.progress import Progress

    try:
        ifc = model.open_ifc(ifc_path)
        products = [p for p in ifc.by_type("IfcProduct") if getattr(p, "Representation", None) is not None
                    and not model.is_excluded(p, NON_PHYSICAL)]
        meshes = model.extract_meshes(ifc, ifc_path, products, Progress(quiet=True))
    except InputError as e:
        raise IfcWorldError(str(e)) from None
    out = []
    for m in meshes:
        entity = ifc.by_id(m.entity_id)
        glass = glass_triangles(entity, m.face_styles, m.styles, len(m.triangles))
        out.append((m.entity_id, m.ifc_type, _role(entity), m.vertices, m.triangles, glass))
    return out


def _cached_elements(ifc_path: str, cache_dir: str | None):
    """The triangulated elements, cached per IFC file content (the iterator takes seconds per model)."""
    key = _digest(ifc_path)
    path = os.path.join(cache_dir, f"ifc3d-{key[:16]}.npz") if cache_dir else None
    if path and os.path.isfile(path):
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            if meta.get("version") == 2:
                out = []
                for k, (eid, cls, role) in enumerate(meta["elements"]):
                    out.append((eid, cls, role, z[f"v{k}"], z[f"t{k}"], z[f"g{k}"]))
                return out
    elements = _triangulate(ifc_path)
    if path:
        os.makedirs(cache_dir, exist_ok=True)
        arrays = {}
        for k, (_, _, _, v, t, g) in enumerate(elements):
            arrays[f"v{k}"], arrays[f"t{k}"], arrays[f"g{k}"] = v, t.astype(np.int32), g
        meta = {"version": 2, "ifc": os.path.abspath(ifc_path),
                "elements": [[int(e[0]), e[1], e[2]] for e in elements]}
        tmp = path + f".tmp{os.getpid()}.npz"
        np.savez_compressed(tmp, meta=json.dumps(meta), **arrays)
        os.replace(tmp, path)
    return elements


def load_storey_world(ifc_path: str, floor_z: float, cache_dir: str | None = None,
                      band: tuple[float, float] = BAND) -> IfcStoreyWorld:
    """The storey's world: every physical element reaching into [floor_z + band[0], floor_z + band[1]]."""
    if not os.path.isfile(ifc_path):
        raise IfcWorldError(f"{ifc_path}: no such IFC file")
    elements = _cached_elements(ifc_path, cache_dir)
    lo, hi = floor_z + band[0], floor_z + band[1]
    world = IfcStoreyWorld(os.path.abspath(ifc_path), floor_z, TriMesh())
    counts: dict[str, int] = {}
    for eid, cls, role, v, t, g in elements:
        if len(t) == 0 or v[:, 2].max() < lo or v[:, 2].min() > hi:
            continue
        counts[role] = counts.get(role, 0) + 1
        world.glass_elements += int(bool(g.any()))
        if g.any():
            world.glass_by_role[role] = world.glass_by_role.get(role, 0) + 1
        surface = np.where(g, GLASS, OPAQUE).astype(np.uint8)
        if role == "door":
            door = TriMesh()
            door.add(v, t, surface, f"{role}:{cls}", element=int(eid))
            world.doors[int(eid)] = door
            continue
        world.mesh.add(v, t, surface, f"{role}:{cls}", element=int(eid))
    world.element_counts = counts
    if world.mesh.triangle_count == 0:
        raise IfcWorldError(f"{ifc_path}: no element of the model reaches z {lo:.2f} .. {hi:.2f} m "
                            f"(the storey's floor at {floor_z:.2f} m)")
    return world
