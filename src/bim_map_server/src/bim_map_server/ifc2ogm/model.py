"""Load and validate an IFC file, read its storeys and extract world-space triangle meshes once."""
import math
import os
import re
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence

import numpy as np

from bim_map_server.ifc2ogm.errors import InputError

SUPPORTED_SCHEMAS = ("IFC2X3", "IFC4", "IFC4X3")
_HEAD_BYTES = 8192
_TAIL_BYTES = 4096
_MAGIC = {
    b"\x89PNG": "a PNG image",
    b"\xff\xd8\xff": "a JPEG image",
    b"%PDF": "a PDF document",
    b"PK\x03\x04": "a ZIP archive (an .ifczip must be unzipped first)",
}


def sanitize_id(text):
    """File-name-safe id: characters outside [A-Za-z0-9._-] become '_'."""
    return re.sub(r"[^A-Za-z0-9._-]", "_", text)


@dataclass(frozen=True)
class Storey:
    """One IfcBuildingStorey: its names and its floor elevation in world metres."""

    entity_id: int
    guid: str
    name: Optional[str]
    id: str
    elevation: float
    index: int  # position in elevation order


@dataclass
class ElementMesh:
    """Triangle mesh of one IFC element in world coordinates (metres), plus what the map needs of it."""

    entity_id: int
    guid: str
    ifc_type: str
    name: Optional[str]
    vertices: np.ndarray  # (N, 3) float64
    triangles: np.ndarray  # (M, 3) int64
    storey_entity_id: Optional[int]  # storey found through containment / aggregation, if any
    semantic_kind: Optional[str] = None  # IfcDoor, IfcWindow or IfcSpace for elements named on the map
    # The surface styles of the element's representation items: per triangle an index into `styles`, each
    # (name, transparency 0..1 or None when the style does not say). Glass is told apart by these.
    face_styles: Optional[np.ndarray] = None
    styles: Optional[list] = None

    @property
    def zmin(self):
        return float(self.vertices[:, 2].min())

    @property
    def zmax(self):
        return float(self.vertices[:, 2].max())

    @property
    def xy_center(self):
        lo = self.vertices[:, :2].min(axis=0)
        hi = self.vertices[:, :2].max(axis=0)
        return (lo + hi) / 2.0


def _check_file(path):
    """Rejects what IfcOpenShell would misread or crash on, with a message saying what it is."""
    try:
        os.fsencode(path).decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(path, "the path is not valid UTF-8 (IfcOpenShell opens UTF-8 paths only): rename it") from None
    if not os.path.exists(path):
        raise InputError(path, "file not found")
    if os.path.isdir(path):
        raise InputError(path, "is a directory, expected an .ifc file")
    size = os.path.getsize(path)
    if size == 0:
        raise InputError(path, "file is empty, expected an IFC STEP file (ISO-10303-21)")
    with open(path, "rb") as stream:
        head = stream.read(_HEAD_BYTES)
        stream.seek(max(0, size - _TAIL_BYTES))
        tail = stream.read()
    for magic, what in _MAGIC.items():
        if head.startswith(magic):
            raise InputError(path, f"is {what}, not an IFC STEP file (ISO-10303-21)")
    text = head.lstrip(b"\xef\xbb\xbf \t\r\n")
    if text.startswith(b"<"):
        raise InputError(path, "looks like ifcXML, which is not supported; expected an IFC STEP file")
    if not text.startswith(b"ISO-10303-21"):
        raise InputError(path, "not an IFC file: no ISO-10303-21 header (expected an IFC STEP file)")
    match = re.search(rb"FILE_SCHEMA\s*\(\s*\(\s*'([^']*)'", head, re.IGNORECASE)
    if match is None:
        raise InputError(path, "IFC header has no FILE_SCHEMA")
    schema = match.group(1).decode("ascii", "replace").upper()
    if not any(schema == s or schema.startswith(s + "_") for s in SUPPORTED_SCHEMAS):
        raise InputError(path, f"unsupported schema {schema} (supported: {', '.join(SUPPORTED_SCHEMAS)})")
    if b"END-ISO-10303-21" not in tail:
        raise InputError(path, "file is truncated: it does not end with END-ISO-10303-21;")


def open_ifc(path):
    """Opens an IFC STEP file or raises InputError naming the file and the problem."""
    import ifcopenshell

    _check_file(path)
    try:
        ifc = ifcopenshell.open(path)
    except ifcopenshell.SchemaError as error:
        raise InputError(path, f"unsupported schema ({error})") from None
    except (ifcopenshell.Error, OSError, RuntimeError, ValueError) as error:
        raise InputError(path, f"cannot be parsed as IFC ({error})") from None
    if not ifc.by_type("IfcProject"):
        raise InputError(path, "contains no IfcProject: not a usable IFC model")
    return ifc


def unit_scale(ifc):
    """Metres per project length unit."""
    import ifcopenshell.util.unit

    return float(ifcopenshell.util.unit.calculate_unit_scale(ifc))


def read_storeys(ifc, path):
    """Storeys sorted by elevation, with unique file-name-safe ids."""
    import ifcopenshell.util.placement

    scale = unit_scale(ifc)
    found = []
    for order, entity in enumerate(ifc.by_type("IfcBuildingStorey")):
        elevation = None
        if entity.ObjectPlacement is not None:
            try:
                matrix = ifcopenshell.util.placement.get_local_placement(entity.ObjectPlacement)
                elevation = float(matrix[2, 3]) * scale
            except Exception:  # a broken placement chain: fall back to the attribute
                elevation = None
        if elevation is None:
            elevation = float(entity.Elevation) * scale if entity.Elevation is not None else 0.0
        if not math.isfinite(elevation):
            raise InputError(path, f"storey '{entity.Name or ''}' (#{entity.id()}) has elevation {elevation}")
        found.append((elevation, order, entity))
    if not found:
        raise InputError(path, "model has no IfcBuildingStorey: nothing to make maps of")
    found.sort(key=lambda item: (item[0], item[1]))
    storeys, used = [], set()
    for index, (elevation, _, entity) in enumerate(found):
        base = sanitize_id(entity.Name) if entity.Name else f"storey{index}"
        storey_id, suffix = base, 2
        while storey_id in used:
            storey_id, suffix = f"{base}_{suffix}", suffix + 1
        used.add(storey_id)
        storeys.append(Storey(entity.id(), entity.GlobalId, entity.Name, storey_id, elevation, index))
    return storeys


def _spatial_parent(element):
    """The next element up the spatial/aggregation/voiding chain, or None."""
    import ifcopenshell.util.element as util

    for parent in (util.get_container(element), util.get_aggregate(element), util.get_nest(element)):
        if parent is not None:
            return parent
    if element.is_a("IfcOpeningElement") and element.VoidsElements:
        return element.VoidsElements[0].RelatingBuildingElement
    fills = getattr(element, "FillsVoids", None)
    if fills:
        return fills[0].RelatingOpeningElement
    return None


def containing_storey(element):
    """Entity id of the storey an element belongs to by containment or aggregation, or None."""
    current = element
    for _ in range(12):  # deeper chains do not occur in real models; guards against cycles
        current = _spatial_parent(current)
        if current is None:
            return None
        if current.is_a("IfcBuildingStorey"):
            return current.id()
    return None


def host_of(element):
    """The element an opening, door or window sits in (usually a wall), or None."""
    if element.is_a("IfcOpeningElement"):
        voids = element.VoidsElements
        return voids[0].RelatingBuildingElement if voids else None
    fills = getattr(element, "FillsVoids", None)
    if fills:
        return host_of(fills[0].RelatingOpeningElement)
    return None


def is_excluded(element, exclude):
    return any(element.is_a(name) for name in exclude)


def _styles(geometry, triangle_count):
    """Per-triangle style indices and the styles' (name, transparency), or (None, None) when unavailable."""
    try:
        ids = np.asarray(geometry.material_ids, dtype=np.int64)
        styles = []
        for material in geometry.materials:
            transparency = getattr(material, "transparency", None)
            if transparency is not None and not math.isfinite(transparency):
                transparency = None
            styles.append((getattr(material, "name", "") or "", transparency))
    except (AttributeError, RuntimeError, TypeError):
        return None, None
    if len(ids) != triangle_count or (len(ids) and (ids.min() < -1 or ids.max() >= len(styles))):
        return None, None
    return ids, styles


def extract_meshes(ifc, path, elements: Sequence, progress, threads=1) -> List[ElementMesh]:
    """Triangulates the given elements once, in world coordinates."""
    import ifcopenshell
    import ifcopenshell.geom
    import ifcopenshell.util.shape

    if not elements:
        return []
    settings = ifcopenshell.geom.settings()
    settings.set("use-world-coords", True)
    # The default 0.5 rad turns a 4 m radius wall into chords up to 12 cm off the arc; 0.1 rad keeps
    # that at 5 mm, and within a quarter cell up to 10 m radii.
    settings.set("mesher-angular-deflection", 0.1)
    total = len(elements)
    by_id: Dict[int, object] = {e.id(): e for e in elements}
    meshes = []
    try:
        iterator = ifcopenshell.geom.iterator(settings, ifc, max(1, threads), include=list(elements))
        ok = iterator.initialize()
        done = 0
        while ok:
            shape = iterator.get()
            done += 1
            progress.count("geometry", done, total)
            element = by_id.get(shape.id)
            if element is None:
                element = ifc.by_id(shape.id)
            geometry = shape.geometry
            vertices = np.array(ifcopenshell.util.shape.get_vertices(geometry), dtype=np.float64)
            triangles = np.asarray(geometry.faces, dtype=np.int64).reshape(-1, 3)
            face_styles, styles = _styles(geometry, len(triangles))
            if len(triangles) and len(vertices):
                meshes.append(
                    ElementMesh(
                        entity_id=element.id(),
                        guid=element.GlobalId,
                        ifc_type=element.is_a(),
                        name=element.Name,
                        vertices=vertices,
                        triangles=triangles,
                        storey_entity_id=containing_storey(element),
                        face_styles=face_styles,
                        styles=styles,
                    )
                )
            if not iterator.next():
                break
    except (RuntimeError, ifcopenshell.Error) as error:
        raise InputError(path, f"geometry could not be computed ({error})") from None
    if len(meshes) < total:
        progress.info(f"geometry: {total - len(meshes)} of {total} elements have no body mesh")
    return meshes
