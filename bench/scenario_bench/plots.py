"""The bench's figures: translational error box plots per method and sequence, convergence-time bars for
global localization, and one trajectory plot (truth vs estimates over the as-built world) per sequence."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402


PALETTE = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf"]


def _colors(methods):
    return {m: PALETTE[i % len(PALETTE)] for i, m in enumerate(methods)}


def error_boxes(path: str, errors: dict, methods: list[str], sequences: list[str]) -> bool:
    """errors[(method, sequence)] = array of translational errors [m] pooled over runs."""
    if not any(len(v) for v in errors.values()):
        return False
    colors = _colors(methods)
    fig, ax = plt.subplots(figsize=(max(6.0, 1.6 * len(sequences) * max(1, len(methods)) ** 0.5 + 2), 4.6))
    width = 0.8 / max(1, len(methods))
    for j, m in enumerate(methods):
        data, pos = [], []
        for i, s in enumerate(sequences):
            e = errors.get((m, s))
            if e is not None and len(e):
                data.append(np.maximum(np.asarray(e) * 100, 0.1))
                pos.append(i - 0.4 + width * (j + 0.5))
        if not data:
            continue
        bp = ax.boxplot(data, positions=pos, widths=width * 0.85, patch_artist=True, showfliers=False,
                        whis=(5, 95), medianprops=dict(color="black"))
        for b in bp["boxes"]:
            b.set_facecolor(colors[m])
            b.set_alpha(0.75)
        ax.plot([], [], "s", color=colors[m], label=m)
    ax.set_xticks(range(len(sequences)))
    ax.set_xticklabels(sequences)
    ax.set_yscale("log")
    ax.set_ylabel("translational error [cm] (log)")
    ax.set_title("Translational error per estimate, all runs pooled (box: quartiles, whiskers: 5-95 %)")
    ax.grid(axis="y", which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return True


def convergence_bars(path: str, conv: dict, methods: list[str], sequences: list[str]) -> bool:
    """conv[(method, sequence)] = (list of convergence times of successful runs, successes, runs)."""
    methods = [m for m in methods if any((m, s) in conv for s in sequences)]
    if not methods:
        return False
    colors = _colors(methods)
    fig, ax = plt.subplots(figsize=(max(6.0, 1.4 * len(sequences) + 2), 4.2))
    width = 0.8 / len(methods)
    top = 1.0
    for j, m in enumerate(methods):
        for i, s in enumerate(sequences):
            if (m, s) not in conv:
                continue
            times, ok, n = conv[(m, s)]
            x = i - 0.4 + width * (j + 0.5)
            if ok:
                mean, std = float(np.mean(times)), float(np.std(times))
                ax.bar(x, mean, width * 0.9, yerr=std if len(times) > 1 else None, color=colors[m], alpha=0.8,
                       capsize=3)
                top = max(top, mean + std)
            ax.text(x, 0, f"{ok}/{n}", ha="center", va="bottom", fontsize=7, rotation=90 if len(methods) > 2 else 0)
            if not ok:
                ax.text(x, 0.06 * top, "failed", ha="center", va="bottom", fontsize=8, color="red", rotation=90)
    ax.set_xticks(range(len(sequences)))
    ax.set_xticklabels(sequences)
    ax.set_xlim(-0.5, len(sequences) - 0.5)
    ax.set_ylim(0, top * 1.15)
    ax.set_ylabel("convergence time [s] (mean, std over runs)")
    ax.set_title("Global localization: time to converge (within 0.5 m for 2 s)\n"
                 "successes / runs at the foot of each bar", fontsize=10)
    ax.legend(handles=[Patch(color=colors[m], label=m) for m in methods], fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return True


def _background(world, design) -> np.ndarray:
    """Light map: what the LiDAR sees in grey, walls of the BIM that are not there in pink."""
    img = np.full(world.cells.shape + (3,), 0.9)
    img[world.cells == 0] = 1.0
    occ = world.cells == 100
    img[occ] = 0.55
    img[(design.cells == 100) & ~occ] = (1.0, 0.75, 0.75)
    return img[::-1]


def trajectory_plot(path: str, sequence: str, world, design, truth, estimates: dict, methods: list[str]) -> None:
    """Truth and each method's estimate (its first good run) over the as-built world."""
    colors = _colors(methods)
    fig, ax = plt.subplots(figsize=(7.5, 6.5))
    x0, x1, y0, y1 = world.extent()
    ax.imshow(_background(world, design), extent=(x0, x1, y0, y1), interpolation="nearest")
    ax.plot(truth.x, truth.y, color="black", lw=1.6, label="ground truth")
    for m in methods:
        est = estimates.get(m)
        if est is None:
            continue
        ax.plot(est.x, est.y, color=colors[m], lw=0.9, alpha=0.9, label=m)
    inside = np.nonzero(world.cells != -1)
    if len(inside[0]):
        r0, r1, c0, c1 = inside[0].min(), inside[0].max(), inside[1].min(), inside[1].max()
        xs = [world.origin[0] + c0 * world.resolution, world.origin[0] + (c1 + 1) * world.resolution]
        ys = [world.origin[1] + r0 * world.resolution, world.origin[1] + (r1 + 1) * world.resolution]
        allx = np.concatenate([truth.x] + [e.x for e in estimates.values() if e is not None])
        ally = np.concatenate([truth.y] + [e.y for e in estimates.values() if e is not None])
        ax.set_xlim(min(xs[0], np.percentile(allx, 0.5)) - 0.5, max(xs[1], np.percentile(allx, 99.5)) + 0.5)
        ax.set_ylim(min(ys[0], np.percentile(ally, 0.5)) - 0.5, max(ys[1], np.percentile(ally, 99.5)) + 0.5)
    ax.set_aspect("equal")
    ax.set_title(f"{sequence}: ground truth and estimates over the as-built world")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
