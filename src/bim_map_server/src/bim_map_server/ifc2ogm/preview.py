"""Render a storey map as a PNG people can read: grid, doors, windows, rooms, legend, scale bar."""
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Patch, Polygon as PolygonPatch
from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

from bim_map_server.ifc2ogm.enclosure import FREE, OCCUPIED

DPI = 100
TARGET_LONG_SIDE_PX = 1400  # small maps are upscaled to about this so labels stay readable
MAX_LONG_SIDE_PX = 2400  # big maps are shown with less than a pixel per cell beyond this
MAX_CELL_PX = 8
DOOR_COLOUR = "#e8590c"
WINDOW_COLOUR = "#1c7ed6"
SPACE_COLOUR = "#2b8a3e"
UNKNOWN_RGB = (0.75, 0.75, 0.75)


def _rgb(grid):
    """8-bit RGB (a float image of a fine map would take gigabytes)."""
    palette = np.full((256, 3), int(UNKNOWN_RGB[0] * 255), np.uint8)
    palette[FREE] = 255
    palette[OCCUPIED] = 0
    return palette[grid]


def _scale_bar_length(width_m):
    """A round length near a fifth of the map width."""
    for length in (100, 50, 20, 10, 5, 2, 1, 0.5):
        if length <= width_m / 4:
            return length
    return 0.25


def _space_label(space):
    if space.name and space.long_name and space.long_name != space.name:
        return f"{space.name} {space.long_name}"
    return space.long_name or space.name or ""


def render_preview(path, grid, frame, title, subtitle, semantics):
    height, width = grid.shape
    long_side = max(width, height)
    cell_px = float(np.clip(TARGET_LONG_SIDE_PX / long_side, min(1.0, MAX_LONG_SIDE_PX / long_side), MAX_CELL_PX))
    map_w_in, map_h_in = width * cell_px / DPI, height * cell_px / DPI
    margin_left, margin_right, margin_top, margin_bottom = 0.7, 0.3, 0.8, 1.0
    fig_w = map_w_in + margin_left + margin_right
    fig_h = map_h_in + margin_top + margin_bottom
    if fig_w < 7.0:  # room for the title and legend on narrow maps
        margin_left += (7.0 - fig_w) / 2
        margin_right += (7.0 - fig_w) / 2
        fig_w = 7.0
    figure = Figure(figsize=(fig_w, fig_h), dpi=DPI)
    FigureCanvasAgg(figure)
    axes = figure.add_axes(
        [margin_left / fig_w, margin_bottom / fig_h, map_w_in / fig_w, map_h_in / fig_h]
    )
    x1 = frame.origin_x + width * frame.resolution
    axes.imshow(
        _rgb(grid),
        extent=(frame.origin_x, x1, frame.origin_y, frame.top_y),
        interpolation="nearest",
        origin="upper",
    )
    for element in semantics:
        ring = np.asarray(element.polygon.exterior.coords)
        if element.ifc_type == "IfcSpace":
            axes.add_patch(
                PolygonPatch(ring, closed=True, fill=False, edgecolor=SPACE_COLOUR, linewidth=1.2, linestyle="--")
            )
            x, y = element.centroid()
            axes.text(
                x, y, _space_label(element), color=SPACE_COLOUR, fontsize=8, ha="center", va="center",
                bbox=dict(boxstyle="round,pad=0.2", facecolor="white", edgecolor="none", alpha=0.75),
            )
        else:
            colour = DOOR_COLOUR if element.ifc_type == "IfcDoor" else WINDOW_COLOUR
            axes.add_patch(
                PolygonPatch(ring, closed=True, facecolor=colour, edgecolor=colour, alpha=0.45, linewidth=1.2)
            )
    axes.set_xlim(frame.origin_x, x1)
    axes.set_ylim(frame.origin_y, frame.top_y)
    axes.set_xlabel("x [m]", fontsize=8)
    axes.set_ylabel("y [m]", fontsize=8)
    axes.tick_params(labelsize=7)
    bar = _scale_bar_length(x1 - frame.origin_x)
    axes.add_artist(
        AnchoredSizeBar(
            axes.transData, bar, f"{bar:g} m", "lower right", pad=0.4, color="black", frameon=True,
            size_vertical=max(frame.resolution, bar / 40), fontproperties={"size": 8},
        )
    )
    figure.text(0.5, 1 - 0.3 / fig_h, title, ha="center", va="center", fontsize=12, weight="bold")
    figure.text(0.5, 1 - 0.6 / fig_h, subtitle, ha="center", va="center", fontsize=9)
    legend = [
        Patch(facecolor="white", edgecolor="black", label="free"),
        Patch(facecolor="black", edgecolor="black", label="occupied"),
        Patch(facecolor=UNKNOWN_RGB, edgecolor="black", label="unknown (outside)"),
        Patch(facecolor=DOOR_COLOUR, label="door"),
        Patch(facecolor=WINDOW_COLOUR, label="window"),
        Patch(facecolor="none", edgecolor=SPACE_COLOUR, linestyle="--", label="space"),
    ]
    figure.legend(
        handles=legend, loc="lower center", ncol=len(legend), fontsize=8, frameon=False,
        bbox_to_anchor=(0.5, 0.0),
    )
    figure.savefig(path, dpi=DPI)
