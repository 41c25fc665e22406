"""The bench's buildings: every usable storey of the bundled IFC models, plus synthetic offices (office.py,
one per seed), split into a tuning set and a report set.

- Tuning set (`TUNE`): a few named storeys and office seeds. Parameters of the localizers may be chosen on
  these and only on these.
- Report set: everything else, including synthetic offices whose seeds are drawn fresh for every report run
  (`--office-seeds` repeats a report). A change to a localizer counts when it improves the report set.

A storey is usable when it has at least `MIN_FREE_AREA` of free floor and is not a copy of a lower storey of
the same model: the same walls (occupied cells overlapping by more than `DUPLICATE_IOU`) around the same free
space (likewise): "T.O. floor" levels or mezzanines cut through the same walls. Storeys with one outline but
their own partitions are kept.
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass

import numpy as np
import yaml

BENCH_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARED_IFC = os.path.normpath(os.path.join(BENCH_DIR, "..", "..", "shared", "data", "ifc"))

MIN_FREE_AREA = 10.0    # m²
DUPLICATE_IOU = 0.85
# The tuning set: model/storey names and office seeds. Nothing else may be tuned on.
TUNE = ("AC20-FZK-Haus/Erdgeschoss", "duplex/Level 1", "office-1", "office-2")
REPORT_OFFICES = 3      # fresh synthetic offices per report run


class BuildingError(Exception):
    pass


@dataclass
class Building:
    """One storey of one model: `name` is MODEL/STOREY, or office-SEED for a synthetic office."""
    name: str
    ifc: str | None = None        # None for offices until written
    storey: str | None = None
    office_seed: int | None = None

    @property
    def slug(self) -> str:
        return re.sub(r"[^A-Za-z0-9._-]+", "_", self.name)


def bundled_models(ifc_dir: str = SHARED_IFC) -> list[str]:
    if not os.path.isdir(ifc_dir):
        return []
    return sorted(os.path.join(ifc_dir, f) for f in os.listdir(ifc_dir) if f.lower().endswith(".ifc"))


def usable_storeys(ifc: str, work_dir: str, log=print) -> list[Building]:
    """The model's usable storeys (converted with ifc2ogm into work_dir, cached)."""
    from .grid import load_map
    from .storey import StoreyError, convert_ifc

    model = os.path.splitext(os.path.basename(ifc))[0]
    try:
        first = convert_ifc(ifc, work_dir, None, log=log)
    except StoreyError as e:
        log(f"[bench] {model}: not usable ({e})")
        return []
    index = os.path.join(work_dir, f"{model}.storeys.yaml")
    with open(index) as f:
        entries = (yaml.safe_load(f) or {}).get("storeys") or []
    del first
    kept, kept_free = [], []

    def iou(a, b):
        union = float((a | b).sum())
        return float((a & b).sum()) / union if union > 0 else 0.0
    for e in entries:
        grid = load_map(os.path.join(work_dir, e["map"]))
        free, occupied = grid.free(), grid.occupied()
        area = float(free.sum()) * grid.resolution ** 2
        name = str(e.get("name") or e.get("id"))
        if area < MIN_FREE_AREA:
            log(f"[bench] {model}/{name}: not used ({area:.1f} m² free < {MIN_FREE_AREA:g} m²)")
            continue
        dup = next((other for other, f2, o2 in kept_free
                    if iou(free, f2) > DUPLICATE_IOU and iou(occupied, o2) > DUPLICATE_IOU), None)
        if dup is not None:
            log(f"[bench] {model}/{name}: not used (a copy of {model}/{dup}: the same walls around the same free "
                f"space, more than {DUPLICATE_IOU:.0%} overlap)")
            continue
        kept.append(Building(f"{model}/{name}", ifc=ifc, storey=name))
        kept_free.append((name, free, occupied))
    return kept


def all_buildings(work_dir: str, office_seeds: list[int], log=print, ifc_dir: str = SHARED_IFC,
                  models: set[str] | None = None) -> list[Building]:
    """Every building (`models`: only these bundled models are converted to find their storeys)."""
    out = []
    for ifc in bundled_models(ifc_dir):
        model = os.path.splitext(os.path.basename(ifc))[0]
        if models is not None and model not in models:
            continue
        out += usable_storeys(ifc, os.path.join(work_dir, "models", model), log)
    seeds = sorted({int(s) for s in office_seeds} | {int(n.split("-", 1)[1]) for n in TUNE if n.startswith("office-")})
    out += [Building(f"office-{s}", office_seed=s) for s in seeds]
    return out


def fresh_office_seeds(n: int = REPORT_OFFICES) -> list[int]:
    """Seeds no tuning has seen: drawn from the operating system's entropy, above the tuning seeds."""
    rng = np.random.default_rng()
    tuned = {int(t.split("-", 1)[1]) for t in TUNE if t.startswith("office-")}
    out = []
    while len(out) < n:
        s = int(rng.integers(1000, 1_000_000))
        if s not in tuned and s not in out:
            out.append(s)
    return out


def select(buildings: list[Building], split: str, names: str | None) -> list[Building]:
    """The buildings of a split (tune | report | all), optionally only those named (comma-separated names or
    model prefixes; `all` = every one)."""
    if split not in ("tune", "report", "all"):
        raise BuildingError(f"unknown split '{split}' (choose tune, report or all)")
    tune = set(TUNE)
    chosen = [b for b in buildings if split == "all" or (b.name in tune) == (split == "tune")]
    if names and names != "all":
        wanted = [n.strip() for n in names.split(",") if n.strip()]
        picked = []
        for w in wanted:
            hits = [b for b in chosen if b.name == w or b.name.split("/")[0] == w]
            if not hits:
                raise BuildingError(f"no building '{w}' in the {split} split (there: {', '.join(b.name for b in chosen)})")
            picked += [h for h in hits if h not in picked]
        chosen = picked
    return chosen
