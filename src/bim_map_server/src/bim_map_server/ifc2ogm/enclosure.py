"""Tell inside from outside with the contour hierarchy of the layer whose doors and windows are closed."""
from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage

FREE = 254
OCCUPIED = 0
UNKNOWN = 205


@dataclass
class Classification:
    """The trinary grid of one storey and what it is made of."""

    grid: np.ndarray  # uint8, map_server values FREE / OCCUPIED / UNKNOWN
    enclosed_regions: int  # connected regions enclosed by structure, pockets below min_room_area left out


def _seal(closed, gap_cells):
    """Morphological closing: joints between walls that miss each other by a few cm stay shut."""
    if gap_cells < 1:
        return closed
    size = 2 * gap_cells + 1
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))
    return cv2.morphologyEx(closed.astype(np.uint8), cv2.MORPH_CLOSE, kernel).astype(bool)


def enclosed_by_structure(closed):
    """Cells in the holes of the closed layer's contours: RETR_CCOMP lists outer boundaries at the
    top level and the boundaries of the regions they enclose (holes) as their children."""
    image = closed.astype(np.uint8)
    contours, hierarchy = cv2.findContours(image, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_SIMPLE)
    holes = np.zeros_like(image)
    if hierarchy is not None:
        hole_contours = [c for c, h in zip(contours, hierarchy[0]) if h[3] != -1]
        cv2.drawContours(holes, hole_contours, -1, 1, thickness=cv2.FILLED)
    return holes.astype(bool) & ~closed


def classify(occupied, closing, frame, min_room_area, seal_gaps):
    """Outside = unknown, inside and not structure = free, structure = occupied.

    `closing` holds the footprints of doors, windows and openings; they are free where they border
    the inside (a door opening), unknown where they stand alone outside.
    """
    closed = _seal(occupied | closing, int(round(seal_gaps / frame.resolution / 2)))
    inside = enclosed_by_structure(closed)
    labels, count = ndimage.label(inside)
    kept = 0
    if count:
        sizes = ndimage.sum_labels(inside, labels, np.arange(1, count + 1))
        big = np.concatenate([[False], sizes * frame.cell_area() >= min_room_area])
        inside = big[labels]
        kept = int(big.sum())
    # Door and window footprints, plus cells the sealing added, join the inside they touch.
    bridge = closed & ~occupied
    bridge_labels, bridge_count = ndimage.label(bridge, structure=np.ones((3, 3)))
    if bridge_count:
        touching = np.unique(bridge_labels[ndimage.binary_dilation(inside) & bridge])
        joins = np.zeros(bridge_count + 1, bool)
        joins[touching] = True
        joins[0] = False
        inside |= joins[bridge_labels]
    grid = np.full(occupied.shape, UNKNOWN, np.uint8)
    grid[inside & ~occupied] = FREE
    grid[occupied] = OCCUPIED
    return Classification(grid, kept)
