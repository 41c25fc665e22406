"""The as-designed storey: converted from IFC by bim_map_server's ifc2ogm (cached), with its sidecar's rooms
and doors, and its pose-graph map from ogm2pgbm (made on demand, cached)."""
from __future__ import annotations

import hashlib
import json
import os
import subprocess
from dataclasses import dataclass, field

import yaml
from shapely.geometry import Polygon
from shapely.validation import make_valid

from .grid import GridMap, load_map
from .ros_tools import find_executable


class StoreyError(Exception):
    """The IFC model or storey cannot be used; the message names the input."""


@dataclass
class Space:
    name: str
    long_name: str
    polygon: Polygon

    label_override: str = ""

    @property
    def label(self) -> str:
        return self.label_override or self.long_name or self.name


@dataclass
class Door:
    name: str
    polygon: Polygon


@dataclass
class Storey:
    model: str
    name: str
    yaml_path: str       # the as-designed map the localizers get
    sidecar_path: str | None
    grid: GridMap
    spaces: list[Space] = field(default_factory=list)
    doors: list[Door] = field(default_factory=list)
    ifc_path: str | None = None     # the model the map was made of (the sidecar says)
    floor_z: float = 0.0            # m: the storey's floor in the map frame (the cut plane minus its height)
    cut_height: float = 0.3         # m above the floor the design map was cut at

    def pbstream(self, quiet: bool = True) -> str:
        """The pose-graph map of the as-designed map (`ogm2pgbm MAP.yaml -o MAP.pbstream`), cached beside it."""
        out = os.path.splitext(self.yaml_path)[0] + ".pbstream"
        exe = find_executable("ogm2pgbm", "ogm2pgbm")
        if os.path.isfile(out) and os.path.getmtime(out) >= max(os.path.getmtime(self.yaml_path), os.path.getmtime(exe)):
            return out
        cmd = [exe, self.yaml_path, "-o", out, "--no-preview", "--threads", "1"]
        if quiet:
            cmd.append("--quiet")
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            raise StoreyError(f"{self.yaml_path}: ogm2pgbm failed: {r.stderr.strip() or r.stdout.strip()}")
        return out


def _polygon(points, what: str, source: str) -> Polygon:
    try:
        p = Polygon(points)
    except (ValueError, TypeError) as e:
        raise StoreyError(f"{source}: {what}: not a polygon ({e})") from None
    if not p.is_valid:
        p = make_valid(p)
        if p.geom_type != "Polygon":
            polys = [g for g in getattr(p, "geoms", []) if g.geom_type == "Polygon"]
            p = max(polys, key=lambda g: g.area) if polys else Polygon()
    return p


def load_storey(yaml_path: str, sidecar_path: str | None = None, model: str = "", name: str = "") -> Storey:
    """A storey from a map_server map and (optionally) its ifc2ogm sidecar."""
    grid = load_map(yaml_path)
    storey = Storey(model=model or os.path.splitext(os.path.basename(yaml_path))[0], name=name,
                    yaml_path=os.path.abspath(yaml_path), sidecar_path=sidecar_path, grid=grid)
    if sidecar_path:
        try:
            with open(sidecar_path) as f:
                side = json.load(f)
        except (OSError, json.JSONDecodeError) as e:
            raise StoreyError(f"{sidecar_path}: cannot read the ifc2ogm sidecar: {e}") from None
        storey.name = storey.name or (side.get("storey") or {}).get("name") or ""
        cut = side.get("cut") or {}
        if cut.get("plane_point") is not None and cut.get("height") is not None:
            storey.cut_height = float(cut["height"])
            storey.floor_z = float(cut["plane_point"][2]) - storey.cut_height
        if side.get("ifc"):
            storey.ifc_path = str(side["ifc"])
        for s in side.get("spaces", []):
            poly = _polygon(s["polygon"], f"space {s.get('name')}", sidecar_path)
            if poly.area > 0.5:
                storey.spaces.append(Space(str(s.get("name") or ""), str(s.get("long_name") or ""), poly))
        # Two flats on one storey repeat room names: tell them apart by the space's own name.
        labels = [s.label for s in storey.spaces]
        for s in storey.spaces:
            if labels.count(s.label) > 1 and s.name and s.name != s.label:
                s.label_override = f"{s.label} ({s.name})"
        for d in side.get("doors", []):
            poly = _polygon(d["polygon"], f"door {d.get('name')}", sidecar_path)
            if not poly.is_empty:
                storey.doors.append(Door(str(d.get("name") or ""), poly))
        if not storey.spaces:
            storey.spaces = rooms_from_map(grid, storey.doors)
    return storey


def rooms_from_map(grid: GridMap, doors: list[Door], min_area: float = 2.0) -> list[Space]:
    """Rooms of a storey whose IFC has no IfcSpace: the free space with the doors closed, split into its
    connected parts. A part narrower than 2.4 m on average and at least 6 m long is a corridor."""
    import cv2
    import numpy as np
    from .grid import rasterize_polygon

    closed = grid.free().copy()
    for d in doors:
        closed &= ~rasterize_polygon(grid, d.polygon.buffer(0.05))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(closed.astype(np.uint8), connectivity=4)
    res = grid.resolution
    out = []
    for i in range(1, n):
        area = stats[i, cv2.CC_STAT_AREA] * res * res
        if area < min_area:
            continue
        mask = (labels == i).astype(np.uint8)
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        c = max(contours, key=cv2.contourArea)[:, 0, :].astype(float)
        xy = np.stack([grid.origin[0] + (c[:, 0] + 0.5) * res, grid.origin[1] + (c[:, 1] + 0.5) * res], axis=1)
        poly = _polygon(xy, f"room {i}", "the map").buffer(res / 2)
        if poly.geom_type != "Polygon":
            poly = max(getattr(poly, "geoms", [poly]), key=lambda g: g.area)
        width = 4.0 * float(cv2.distanceTransform(mask, cv2.DIST_L2, 5)[mask > 0].mean()) * res
        kind = "Corridor" if width <= 2.4 and area / max(width, 1e-6) >= 6.0 else "Room"
        out.append(Space(f"{kind} {len(out) + 1}", "", poly))
    return out


def _file_digest(path: str) -> str:
    st = os.stat(path)
    return hashlib.sha1(f"{os.path.abspath(path)}:{st.st_size}:{st.st_mtime_ns}".encode()).hexdigest()


def _converter_digest() -> str:
    """The installed ifc2ogm's sources: a conversion is redone when the converter changed."""
    try:
        import bim_map_server
    except ImportError:
        return ""
    root = os.path.dirname(os.path.abspath(bim_map_server.__file__))
    h = hashlib.sha1()
    for dirpath, _, files in sorted(os.walk(root)):
        for f in sorted(files):
            if f.endswith(".py"):
                with open(os.path.join(dirpath, f), "rb") as fh:
                    h.update(fh.read())
    return h.hexdigest()


def convert_ifc(ifc: str, out_dir: str, storey: str | None = None, resolution: float = 0.05,
                log=print) -> Storey:
    """Converts one storey of an IFC model with ifc2ogm into out_dir (reused when the IFC is unchanged).

    Without `storey`, the storey whose elevation is closest to 0 (the map server's default) is taken."""
    if not os.path.isfile(ifc):
        raise StoreyError(f"{ifc}: no such IFC file")
    model = os.path.splitext(os.path.basename(ifc))[0]
    stamp_path = os.path.join(out_dir, ".ifc2ogm-stamp.json")
    stamp = {"ifc": _file_digest(ifc), "resolution": resolution, "converter": _converter_digest()}
    index_path = None
    if os.path.isfile(stamp_path):
        with open(stamp_path) as f:
            if json.load(f) == stamp:
                index_path = os.path.join(out_dir, f"{model}.storeys.yaml")
    if index_path is None or not os.path.isfile(index_path):
        log(f"[bench] converting {ifc} with ifc2ogm ...")
        cmd = [find_executable("bim_map_server", "ifc2ogm"), ifc, "--out", out_dir, "--resolution", str(resolution),
               "--quiet"]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            raise StoreyError(r.stderr.strip() or f"{ifc}: ifc2ogm failed with exit code {r.returncode}")
        with open(stamp_path, "w") as f:
            json.dump(stamp, f)
        index_path = os.path.join(out_dir, f"{model}.storeys.yaml")
    with open(index_path) as f:
        index = yaml.safe_load(f)
    entries = index.get("storeys") or []
    if not entries:
        raise StoreyError(f"{ifc}: the model has no storeys")
    if storey is None:
        entry = min(entries, key=lambda e: abs(float(e.get("elevation", 0.0))))
    else:
        matches = [e for e in entries if storey in (str(e.get("name")), str(e.get("id")))]
        if not matches:
            names = ", ".join(f"'{e.get('name')}'" for e in entries)
            raise StoreyError(f"{ifc}: no storey '{storey}' (the model has {names})")
        entry = matches[0]
    return load_storey(os.path.join(out_dir, entry["map"]), os.path.join(out_dir, entry["semantics"]), model,
                       str(entry.get("name") or entry.get("id")))
