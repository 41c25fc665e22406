"""The conversion, step by step: load, triangulate once, cut every storey, classify, write."""
import math
import os
from dataclasses import dataclass, field
from typing import Dict, List

import numpy as np

from bim_map_server import cell_coverage
from bim_map_server.ifc2ogm import incline, model, semantics
from bim_map_server.ifc2ogm.config import CLOSING_ENTITIES, DEFAULT_EXCLUDE, ConverterConfig
from bim_map_server.ifc2ogm.enclosure import FREE, OCCUPIED, classify
from bim_map_server.ifc2ogm.errors import InputError
from bim_map_server.ifc2ogm.frame import MapFrame, grid_phase
from bim_map_server.ifc2ogm.progress import Progress
from bim_map_server.ifc2ogm.raster import layer_cells
from bim_map_server.ifc2ogm.section import cut_mesh, section_geometry
from bim_map_server.ifc2ogm.writer import (
    StagedOutput,
    write_json,
    write_map_yaml,
    write_pgm,
    write_storey_index,
)

MAX_CELLS = 250_000_000  # beyond this a layer needs gigabytes: a unit or stray-element problem
# A storey this far above or below every element of its model is a units or typing error (3000 for 3.0 m,
# an absolute height above sea level with relative geometry): its map would be empty. Within it, storeys
# above the geometry are normal (a roof level at the top of the walls) and only warned about when empty.
ABSURD_ELEVATION_M = 100.0
SPATIAL_CONTAINERS = ("IfcBuilding", "IfcBuildingStorey")


@dataclass
class StoreySection:
    """What the cut of one storey hit, before rasterization."""

    storey: model.Storey
    cut: incline.StoreyCut
    structure: List[tuple] = field(default_factory=list)  # (mesh, segments)
    closing: List[tuple] = field(default_factory=list)  # (footprint polygon, host mesh or None)
    semantic_meshes: List[object] = field(default_factory=list)

    def bounds(self):
        boxes = [seg.reshape(-1, 2) for _, seg in self.structure]
        # Clipped footprints lie within their host; their raw hulls may reach far out (487.ifc).
        boxes += [np.asarray(p.exterior.coords)[:, :2] for p, host in self.closing if host is None]
        boxes += [m.vertices[:, :2] for m in self.semantic_meshes]
        if not boxes:
            return None
        points = np.concatenate(boxes)
        return points.min(axis=0), points.max(axis=0)


@dataclass
class StoreyMap:
    """One storey's finished map and where its files are."""

    storey: model.Storey
    cut: incline.StoreyCut
    grid: np.ndarray
    semantics: list
    elements_cut: int
    free_area_m2: float
    occupied_area_m2: float
    files: Dict[str, str] = field(default_factory=dict)


@dataclass
class ConversionResult:
    model: str
    frame: MapFrame
    maps: List[StoreyMap]
    index_path: str


def model_stem(ifc_path):
    return model.sanitize_id(os.path.splitext(os.path.basename(ifc_path))[0])


def _check_options(config, path):
    for name, value in (("--resolution", config.resolution), ("--height", config.cut_height)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise InputError(path, f"{name} must be a positive number of metres, got {value}")
    if not (math.isfinite(config.padding) and config.padding >= 0):
        raise InputError(path, f"--padding must be >= 0 m, got {config.padding}")


def _storey_list(storeys):
    return ", ".join(f"'{s.name or ''}' (id {s.id}, {s.elevation:.2f} m)" for s in storeys)


def _find_storey(storeys, key, path):
    for storey in storeys:
        if key in (storey.name, storey.id, storey.guid):
            return storey
    raise InputError(path, f"unknown storey '{key}'; available storeys: {_storey_list(storeys)}")


def _validated_exclude(ifc, exclude, progress):
    """Keeps the names, warning about user-given ones this schema does not know (they match nothing)."""
    import ifcopenshell.ifcopenshell_wrapper as wrapper

    try:
        schema = wrapper.schema_by_name(ifc.schema_identifier)
    except Exception:
        return tuple(exclude)
    for name in exclude:
        try:
            schema.declaration_by_name(name)
        except Exception:
            if name not in DEFAULT_EXCLUDE:
                progress.warn(f"--exclude {name}: no such entity in {ifc.schema_identifier}, ignored")
    return tuple(exclude)


@dataclass
class Source:
    """The opened model and what the options select in it."""

    path: str
    ifc: object
    storeys: List[model.Storey]
    selected: List[model.Storey]
    manual_incline: Dict[int, tuple]  # storey entity id -> (deg about X, deg about Y)
    exclude: tuple


@dataclass
class BuildingElements:
    """The meshes of the model, sorted by the role they play in the maps."""

    structure: List[model.ElementMesh]  # cut into the occupied layer
    closing: List[tuple]  # (mesh, host mesh to clip to or None): close the envelope
    semantic: List[model.ElementMesh]  # doors, windows, spaces
    long_names: Dict[int, str]
    floors: List[incline.FloorSurface]
    center_xy: np.ndarray
    z_range: tuple  # lowest and highest z of all meshes, m


def convert(config: ConverterConfig, progress: Progress = None) -> ConversionResult:
    """Runs step 1 of OGM2PGBM on one model; raises InputError for bad input, leaving no output."""
    progress = progress or Progress(quiet=True)
    source = _open(config, progress)
    elements = _triangulate(source, config, progress)
    _check_elevations(source, elements)
    # Every storey is cut, also when only some are written, so that all maps share one frame.
    sections = [_cut_storey(storey, elements, source, config) for storey in source.storeys]
    frame = _shared_frame(sections, config, source.path)
    progress.info(f"map frame {frame.width} x {frame.height} cells at {frame.resolution} m")
    selected_ids = {s.entity_id for s in source.selected}
    host_footprints = {}  # host entity id -> its footprint seen from above, shared by the storeys
    maps = []
    for section in [s for s in sections if s.storey.entity_id in selected_ids]:
        storey, cut = section.storey, section.cut
        tilt = "" if cut.source == "flat" else f" {cut.inclination_deg:.2f} deg"
        progress.info(
            f"storey {len(maps) + 1}/{len(selected_ids)} {storey.name or storey.id} "
            f"(elevation {storey.elevation:.2f} m, cut {cut.source}{tilt})"
        )
        maps.append(_rasterize(section, frame, elements, source, config, host_footprints, progress))
    index_path = _write_outputs(source, config, frame, maps)
    return ConversionResult(model_stem(source.path), frame, maps, index_path)


def _open(config, progress):
    path = os.path.abspath(config.ifc_path)
    _check_options(config, path)
    ifc = model.open_ifc(path)
    storeys = model.read_storeys(ifc, path)
    selected = [_find_storey(storeys, key, path) for key in config.storeys] if config.storeys else storeys
    selected = sorted({s.entity_id: s for s in selected}.values(), key=lambda s: s.index)
    manual = {_find_storey(storeys, key, path).entity_id: angles for key, angles in config.incline.items()}
    if not ifc.by_type("IfcWall"):
        raise InputError(path, "model has no walls (IfcWall): there is no structure to cut")
    exclude = _validated_exclude(ifc, config.exclude, progress)
    return Source(path, ifc, storeys, selected, manual, exclude)


def _triangulate(source, config, progress):
    ifc, path = source.ifc, source.path
    products = [p for p in ifc.by_type("IfcProduct") if getattr(p, "Representation", None) is not None]
    structure_ids = {
        p.id() for p in products if not model.is_excluded(p, source.exclude) and p.is_a() not in SPATIAL_CONTAINERS
    }
    # Excluded doors, windows, openings and slabs are still needed: for semantics, closing, floors.
    keep_types = semantics.SEMANTIC_TYPES + CLOSING_ENTITIES + ("IfcSlab",)
    needed = [p for p in products if p.id() in structure_ids or any(p.is_a(t) for t in keep_types)]
    progress.info(f"{path}: {ifc.schema}, {len(source.storeys)} storeys, triangulating {len(needed)} elements")
    meshes = model.extract_meshes(ifc, path, needed, progress, config.geometry_threads)
    entity = {m.entity_id: ifc.by_id(m.entity_id) for m in meshes}

    structure = [m for m in meshes if m.entity_id in structure_ids]
    if not any(entity[m.entity_id].is_a("IfcWall") for m in structure):
        raise InputError(path, "model has no wall geometry to cut (all IfcWall excluded or without body)")
    mesh_by_id = {m.entity_id: m for m in meshes}
    closing = [
        (m, _clipping_host(m, model.host_of(entity[m.entity_id]), mesh_by_id))
        for m in meshes
        if any(entity[m.entity_id].is_a(t) for t in CLOSING_ENTITIES)
    ]
    for mesh in meshes:
        mesh.semantic_kind = semantics.semantic_kind(entity[mesh.entity_id])
    semantic = [m for m in meshes if m.semantic_kind is not None]
    floors = [incline.floor_surface(m) for m in meshes if incline.is_floor_slab(entity[m.entity_id])]
    all_xy = np.concatenate([m.vertices[:, :2] for m in structure])
    return BuildingElements(
        structure=structure,
        closing=closing,
        semantic=semantic,
        long_names={m.entity_id: getattr(entity[m.entity_id], "LongName", None) for m in semantic},
        floors=[f for f in floors if f is not None],
        center_xy=(all_xy.min(axis=0) + all_xy.max(axis=0)) / 2,
        z_range=(min(m.zmin for m in meshes), max(m.zmax for m in meshes)),
    )


def _check_elevations(source, elements):
    """Rejects a selected storey far outside the model's geometry, naming it and the way around it."""
    zmin, zmax = elements.z_range
    for storey in source.selected:
        distance = max(zmin - storey.elevation, storey.elevation - zmax)
        if distance > ABSURD_ELEVATION_M:
            raise InputError(
                source.path,
                f"storey '{storey.name or ''}' (id {storey.id}): elevation {storey.elevation:.2f} m is "
                f"{distance:.2f} m outside the model's geometry (z {zmin:.2f} .. {zmax:.2f} m): a wrong "
                "Elevation or placement (units?); convert the other storeys with --storey",
            )


def _cut_storey(storey, elements, source, config):
    cut = incline.storey_cut(
        storey.elevation,
        config.cut_height,
        incline.main_floor(elements.floors, storey.elevation),
        source.manual_incline.get(storey.entity_id),
        config.auto_incline,
        config.min_inclination_deg,
        elements.center_xy,
    )
    section = StoreySection(storey, cut)
    for mesh in elements.structure:
        segments = cut_mesh(mesh.vertices, mesh.triangles, cut.plane)
        if len(segments):
            section.structure.append((mesh, segments))
    for mesh, host in elements.closing:
        if semantics.cut_passes_through(mesh, cut.plane):
            footprint = semantics.convex_footprint(mesh)
            if footprint is not None:
                section.closing.append((footprint, host))
    known = {s.entity_id for s in source.storeys}
    section.semantic_meshes = [
        m for m in elements.semantic if semantics.belongs_to_storey(m, storey, cut.plane, known)
    ]
    return section


def _write_outputs(source, config, frame, maps):
    """Writes every storey's files and the storey index, all or nothing; returns the index path."""
    stem = model_stem(source.path)
    index_name = f"{stem}.storeys.yaml"
    with StagedOutput(config.out_dir) as output:
        for storey_map in maps:
            _write_storey(output, stem, source, storey_map, frame, config)
        entries = [
            {
                "name": m.storey.name,
                "id": m.storey.id,
                "elevation": m.storey.elevation,
                "map": m.files["yaml"],
                "semantics": m.files["json"],
                "preview": m.files["png"],
            }
            for m in maps
        ]
        write_storey_index(
            output.path(index_name), stem, source.path, source.ifc.schema, config.frame_id, frame,
            config.cut_height, entries,
        )
        output.commit()
    for storey_map in maps:
        storey_map.files = {kind: os.path.join(output.out_dir, name) for kind, name in storey_map.files.items()}
    return os.path.join(output.out_dir, index_name)


def _clipping_host(mesh, host, mesh_by_id):
    """The wall whose footprint limits this closing element's footprint, if that is safe.

    Opening solids are drawn thicker than their wall, some exporters even as wedges reaching far into
    the room (487.ifc), so their convex hull is clipped to the host wall seen from above. That view
    covers the gap only where wall remains above the opening; openings reaching the wall top keep
    their hull.
    """
    host_mesh = mesh_by_id.get(host.id()) if host is not None else None
    if host_mesh is None or host_mesh.zmax <= mesh.zmax + 0.01:
        return None
    return host_mesh


def _shared_frame(sections, config, path):
    boxes = [b for b in (s.bounds() for s in sections) if b is not None]
    if not boxes:
        raise InputError(path, f"no storey cut at {config.cut_height} m meets any structure")
    lo = np.min([b[0] for b in boxes], axis=0)
    hi = np.max([b[1] for b in boxes], axis=0)
    phase = (0.0, 0.0)
    if config.align_grid:
        segments = [seg.reshape(-1, 2, 2) for s in sections for _, seg in s.structure]
        phase = grid_phase(np.concatenate(segments) if segments else np.zeros((0, 2, 2)), config.resolution)
    frame = MapFrame.around(lo[0], lo[1], hi[0], hi[1], config.resolution, config.padding, phase)
    if frame.width * frame.height > MAX_CELLS:
        raise InputError(
            path,
            f"the map would be {frame.width} x {frame.height} cells ({hi[0] - lo[0]:.0f} x {hi[1] - lo[1]:.0f} m "
            f"at {config.resolution} m); use a coarser --resolution or exclude far-away elements",
        )
    return frame


def _rasterize(section, frame, elements, source, config, host_footprints, progress):
    occupied = layer_cells(frame, [section_geometry(segments) for _, segments in section.structure])
    doors_closed = []
    for footprint, host in section.closing:
        if host is not None:
            if host.entity_id not in host_footprints:
                host_footprints[host.entity_id] = semantics.projected_footprint(host.vertices, host.triangles)
            footprint = footprint.intersection(host_footprints[host.entity_id])
        doors_closed.append(footprint)
    closing = layer_cells(frame, doors_closed)
    result = classify(occupied, closing, frame, config.min_room_area, config.seal_gaps)
    storey = section.storey
    if result.enclosed_regions == 0:
        progress.warn(
            f"storey {storey.name or storey.id}: no free space enclosed by structure at the cut "
            f"(z = {section.cut.plane.point[2]:.2f} m); the map is unknown and occupied only"
        )
    known = {s.entity_id for s in source.storeys}
    named = semantics.storey_semantics(elements.semantic, storey, section.cut.plane, known, elements.long_names)
    area = frame.cell_area()
    return StoreyMap(
        storey=storey,
        cut=section.cut,
        grid=result.grid,
        semantics=named,
        elements_cut=len(section.structure),
        free_area_m2=float(np.count_nonzero(result.grid == FREE) * area),
        occupied_area_m2=float(np.count_nonzero(result.grid == OCCUPIED) * area),
    )


def _write_storey(output, stem, source, storey_map, frame, config):
    from bim_map_server.ifc2ogm.preview import render_preview

    storey, cut = storey_map.storey, storey_map.cut
    base = f"{stem}_{storey.id}"
    names = {kind: f"{base}.{kind}" for kind in ("pgm", "yaml", "png", "json")}
    write_pgm(output.path(names["pgm"]), storey_map.grid)
    write_map_yaml(output.path(names["yaml"]), names["pgm"], frame)
    by_type = {t: [e.to_json() for e in storey_map.semantics if e.ifc_type == t] for t in semantics.SEMANTIC_TYPES}
    origin = [round(frame.origin_x, 6), round(frame.origin_y, 6), 0.0]
    write_json(
        output.path(names["json"]),
        {
            "model": stem,
            "ifc": source.path,
            "schema": source.ifc.schema,
            "storey": {
                "name": storey.name,
                "id": storey.id,
                "guid": storey.guid,
                "elevation": round(storey.elevation, 6),
            },
            "cut": {
                "height": config.cut_height,
                "inclination_deg": round(cut.inclination_deg, 4),
                "inclination_source": cut.source,
                "plane_point": [round(float(v), 6) for v in cut.plane.point],
                "plane_normal": [round(float(v), 8) for v in cut.plane.normal],
            },
            # How the cut became cells: the section height and the rasterization rule (cell_coverage).
            "raster": {"section_height_m": config.cut_height, **cell_coverage.describe(frame.resolution),
                       "grid_phase_m": list(frame.phase)},
            "map": {
                "yaml": names["yaml"],
                "resolution": frame.resolution,
                "origin": origin,
                "width": frame.width,
                "height": frame.height,
            },
            "excluded_entities": list(source.exclude),
            "stats": {
                "free_area_m2": round(storey_map.free_area_m2, 4),
                "occupied_area_m2": round(storey_map.occupied_area_m2, 4),
                "elements_cut": storey_map.elements_cut,
            },
            "doors": by_type["IfcDoor"],
            "windows": by_type["IfcWindow"],
            "spaces": by_type["IfcSpace"],
        },
    )
    subtitle = (
        f"elevation {storey.elevation:.2f} m, cut {config.cut_height:.2f} m above the floor"
        + (f", inclined {cut.inclination_deg:.1f}° ({cut.source})" if cut.source != "flat" else "")
        + f", {frame.resolution:g} m/cell, free {storey_map.free_area_m2:.1f} m²"
    )
    render_preview(
        output.path(names["png"]),
        storey_map.grid,
        frame,
        f"{stem} — {storey.name or storey.id}",
        subtitle,
        storey_map.semantics,
    )
    storey_map.files = {kind: name for kind, name in names.items()}  # relative to the output folder
