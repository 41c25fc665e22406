"""The storey's layers as map cells: polygons in world XY, turned into cells by the project's one rule
(bim_map_server.cell_coverage: a cell is set when at least half of it is covered, thin parts keep their
centre line)."""
import numpy as np
import shapely

from bim_map_server.cell_coverage import occupied_cells


def layer_cells(frame, polygons):
    """Full-map boolean layer of the union of the polygons."""
    layer = np.zeros((frame.height, frame.width), bool)
    polygons = [p for p in polygons if p is not None and not p.is_empty]
    if polygons:
        occupied_cells(shapely.union_all(polygons), frame.cell_layout()).paint_into(layer)
    return layer

