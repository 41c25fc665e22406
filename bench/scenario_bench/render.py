"""Pictures of the as-built worlds: what the LiDAR sees, the furniture's footprints, how the walls differ
from the design, the robot's route and the people's walks."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from .grid import FREE, OCCUPIED, GridMap, rasterize_polygon  # noqa: E402

COLORS = {
    "free": (1.0, 1.0, 1.0), "unknown": (0.78, 0.78, 0.78), "occupied": (0.0, 0.0, 0.0),
    "wall_removed": (0.95, 0.45, 0.45), "wall_added": (0.15, 0.35, 0.95), "furniture": (0.55, 0.35, 0.2),
    "clutter": (0.85, 0.5, 0.0), "route": (0.0, 0.6, 0.25), "people": (0.75, 0.1, 0.6),
}


def world_image(world: GridMap, design: GridMap, furniture_mask: np.ndarray | None = None) -> np.ndarray:
    """RGB image (row 0 = top) of a world on the design's grid: walls that differ from the design coloured."""
    img = np.empty(world.cells.shape + (3,), float)
    img[:] = COLORS["unknown"]
    img[world.cells == FREE] = COLORS["free"]
    occ = world.cells == OCCUPIED
    img[occ] = COLORS["occupied"]
    removed = (design.cells == OCCUPIED) & ~occ
    img[removed] = COLORS["wall_removed"]
    added = occ & (design.cells != OCCUPIED)
    if furniture_mask is not None:
        img[added & furniture_mask] = COLORS["furniture"]
        img[added & ~furniture_mask] = COLORS["wall_added"]
    else:
        img[added] = COLORS["wall_added"]
    return img[::-1]


def draw_world(ax, world: GridMap, design: GridMap, pieces=(), route=None, people=None, title: str = "",
               furniture_mask=None):
    x0, x1, y0, y1 = world.extent()
    ax.imshow(world_image(world, design, furniture_mask), extent=(x0, x1, y0, y1), interpolation="nearest")
    for p in pieces:
        xy = np.asarray(p.footprint.exterior.coords)
        ax.plot(xy[:, 0], xy[:, 1], lw=0.6, color=COLORS["clutter" if p.category == "clutter" else "furniture"],
                alpha=0.8)
    if people is not None:
        for pid in np.unique(people["id"]):
            m = people["id"] == pid
            ax.plot(people["x"][m], people["y"][m], lw=0.7, color=COLORS["people"], alpha=0.55)
    if route is not None:
        ax.plot(route.x, route.y, lw=1.0, color=COLORS["route"])
        ax.plot(route.x[0], route.y[0], "o", ms=6, color=COLORS["route"])
    ax.set_title(title, fontsize=10)
    ax.set_aspect("equal")
    # Crop to what is inside the building (plus a margin).
    inside = np.nonzero(world.cells != -1)
    if len(inside[0]):
        r0, r1, c0, c1 = inside[0].min(), inside[0].max(), inside[1].min(), inside[1].max()
        m = 0.5
        ax.set_xlim(world.origin[0] + c0 * world.resolution - m, world.origin[0] + (c1 + 1) * world.resolution + m)
        ax.set_ylim(world.origin[1] + r0 * world.resolution - m, world.origin[1] + (r1 + 1) * world.resolution + m)
    ax.set_xlabel("x [m]", fontsize=8)
    ax.set_ylabel("y [m]", fontsize=8)
    ax.tick_params(labelsize=7)


def legend_handles(with_people: bool):
    h = [Patch(color=COLORS["occupied"], label="seen by the LiDAR (0.3 m)"),
         Patch(color=COLORS["furniture"], label="furniture / clutter at LiDAR height"),
         Line2D([], [], color=COLORS["furniture"], lw=1, label="furniture footprint"),
         Line2D([], [], color=COLORS["clutter"], lw=1, label="clutter footprint"),
         Patch(color=COLORS["wall_removed"], label="wall in the BIM, missing or moved"),
         Patch(color=COLORS["wall_added"], label="wall not in the BIM (added, moved)"),
         Line2D([], [], color=COLORS["route"], lw=1.5, label="robot route (o = start)")]
    if with_people:
        h.append(Line2D([], [], color=COLORS["people"], lw=1, label="walking people"))
    return h


def render_worlds(path: str, scen, people_by_world: dict | None = None, furniture_masks: dict | None = None) -> None:
    """One picture with S1, S2 and S3 side by side."""
    names = list(scen.worlds)
    fig, axes = plt.subplots(1, len(names), figsize=(5.2 * len(names), 5.6))
    for ax, name in zip(np.atleast_1d(axes), names):
        w = scen.worlds[name]
        people = (people_by_world or {}).get(name)
        mask = (furniture_masks or {}).get(name)
        if mask is None:
            mask = np.zeros(w.grid.cells.shape, bool)
            for p in w.pieces:
                for part in p.parts:
                    mask |= rasterize_polygon(w.grid, part)
        draw_world(ax, w.grid, scen.design, w.pieces, scen.route, people,
                   f"{name}: {len([p for p in w.pieces if p.category == 'furniture'])} furniture, "
                   f"{len([p for p in w.pieces if p.category == 'clutter'])} clutter, "
                   f"{len(w.changes)} wall changes", mask)
    fig.legend(handles=legend_handles(bool(people_by_world)), loc="lower center", ncol=4, fontsize=8, frameon=False)
    fig.suptitle(f"{scen.storey.model} {scen.storey.name}: as-built worlds (route {scen.route.length:.0f} m, "
                 f"{scen.route.duration:.0f} s)", fontsize=11)
    fig.tight_layout(rect=(0, 0.07, 1, 0.96))
    fig.savefig(path, dpi=130)
    plt.close(fig)
