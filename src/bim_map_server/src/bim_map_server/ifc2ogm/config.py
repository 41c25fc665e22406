"""Options of one conversion, with their defaults and the default entity exclusion list."""
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

# Entities that are not permanent structure a LiDAR sees at the cut, or not building parts at all.
# Doors, windows and openings are left out so door openings come out free; they still close the
# envelope for the inside/outside test. IfcCovering (ceilings, floorings, claddings: finishes) is left
# out because in the bundled models (duplex) it is ceilings only. IfcBuildingElementProxy is kept: tools
# export real structure as proxies, and the bundled proxies (crane hall banding strips at 1.2-2.1 m) do
# not reach the cut. IfcPlate is kept: glazed curtain-wall panels bound rooms and a robot must not plan
# through them (exclude it to see glazing as free, like windows).
DEFAULT_EXCLUDE = (
    "IfcSpace",
    "IfcDoor",
    "IfcWindow",
    "IfcOpeningElement",
    "IfcFurnishingElement",
    "IfcSite",
    "IfcAnnotation",
    "IfcVirtualElement",
    "IfcDistributionElement",
    "IfcGeographicElement",
    "IfcTransportElement",
    "IfcCovering",
    "IfcReinforcingElement",
    "IfcCivilElement",
    "IfcStructuralItem",
    "IfcGrid",
    "IfcSpatialZone",
    "IfcExternalSpatialElement",
)

# Elements whose footprints close the envelope in the inside/outside layer (doors and windows closed).
# Plates are here so an excluded glazing still closes a curtain wall.
CLOSING_ENTITIES = ("IfcDoor", "IfcWindow", "IfcOpeningElement", "IfcPlate")


@dataclass
class ConverterConfig:
    """Everything one run of the converter needs; defaults match the command line's."""

    ifc_path: str
    out_dir: str
    resolution: float = 0.05  # m per cell, as map_server's yaml
    cut_height: float = 0.3  # m above the storey floor: a LiDAR mounted low on a robot
    storeys: Optional[List[str]] = None  # names or ids; None = all storeys
    exclude: Tuple[str, ...] = DEFAULT_EXCLUDE
    padding: float = 1.0  # m of unknown around the union of all storeys' content
    # Shift the grid by a sub-cell offset so that the structure's axis-parallel faces fall on cell boundaries
    # as well as they can (frame.grid_phase); False: the grid starts at a multiple of the resolution.
    align_grid: bool = True
    auto_incline: bool = True  # tilt the cut with an inclined main floor slab
    incline: Dict[str, Tuple[float, float]] = field(default_factory=dict)  # storey -> (deg about X, Y)
    min_inclination_deg: float = 0.5  # slabs flatter than this count as flat
    min_room_area: float = 0.25  # m²; smaller enclosed pockets (wall cavities, shafts) stay unknown
    seal_gaps: float = 0.1  # m; gaps narrower than this in the envelope do not let the outside in
    frame_id: str = "map"
    # IfcOpenShell 0.9's iterator ran the bundled models 1.3-1.8x slower with 2 threads than with 1 on
    # our 2-core machines (each thread repeats work shared in a single one), so one is the default.
    geometry_threads: int = 1
