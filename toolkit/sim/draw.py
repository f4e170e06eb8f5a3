"""Top-down and side views of a scene, obstacles drawn to scale, with optional flights."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull

from toolkit.sim.geometry import surface_points
from toolkit.sim.scene import Scene

OUTCOME_COLORS = {
    "success": "tab:green",
    "crash": "tab:red",
    "timeout": "tab:orange",
    None: "tab:blue",
}


def _outline(points2d: np.ndarray) -> np.ndarray:
    hull = ConvexHull(points2d)
    return points2d[hull.vertices]


def draw_scene(ax_top, ax_side, scene: Scene) -> None:
    """Draw obstacles, bounds, start and goal. Every primitive is convex, so the outline of
    its projection is the convex hull of its projected surface points."""
    from matplotlib.patches import Circle, Polygon, Rectangle

    lo, hi = scene.bounds_min, scene.bounds_max
    for ax, (i, j) in ((ax_top, (0, 1)), (ax_side, (0, 2))):
        ax.add_patch(
            Rectangle(
                (lo[i], lo[j]), hi[i] - lo[i], hi[j] - lo[j], fill=False, ls="--", ec="0.5", lw=0.8
            )
        )
        for ob in scene.obstacles:
            pts = surface_points(ob)[:, [i, j]]
            ax.add_patch(
                Polygon(_outline(pts), closed=True, fc="0.55", ec="0.25", lw=0.6, alpha=0.8)
            )
        s, g = scene.start_position, scene.goal_position
        ax.add_patch(
            Circle((g[i], g[j]), scene.goal_radius, fc="gold", ec="darkgoldenrod", alpha=0.5)
        )
        ax.plot(s[i], s[j], "k^", ms=7, label="start")
        ax.plot(g[i], g[j], "*", color="darkgoldenrod", ms=10, label="goal")
        ax.set_aspect("equal")
        ax.set_xlim(lo[i] - 0.5, hi[i] + 0.5)
        ax.set_ylim((lo[j] - 0.5) if j != 2 else 0.0, hi[j] + 0.5)
        ax.set_xlabel("x [m]")
    ax_top.set_ylabel("y [m]")
    ax_side.set_ylabel("z [m]")
    ax_side.axhline(0.0, color="saddlebrown", lw=1.5)
    ax_top.set_title("top")
    ax_side.set_title("side")


def plot_scene(
    scene: Scene,
    path: str | Path,
    trajectories: Sequence[np.ndarray] = (),
    outcomes: Sequence[str | None] = (),
    title: str | None = None,
) -> Path:
    """Write a PNG with the top-down view above the side view; one line per trajectory,
    coloured by outcome ("success", "crash", "timeout")."""
    from toolkit.utils.plotting import pyplot

    plt = pyplot()
    lo, hi = scene.bounds_min, scene.bounds_max
    w = 9.0
    ratio_top = (hi[1] - lo[1] + 1) / (hi[0] - lo[0] + 1)
    ratio_side = (hi[2] + 0.5) / (hi[0] - lo[0] + 1)
    fig, (ax_top, ax_side) = plt.subplots(
        2,
        1,
        figsize=(w, w * (ratio_top + ratio_side) + 1.6),
        gridspec_kw={"height_ratios": [ratio_top, ratio_side]},
    )
    draw_scene(ax_top, ax_side, scene)
    outcomes = list(outcomes) + [None] * (len(trajectories) - len(outcomes))
    for traj, outcome in zip(trajectories, outcomes, strict=True):
        traj = np.asarray(traj)
        color = OUTCOME_COLORS.get(outcome, "tab:blue")
        ax_top.plot(traj[:, 0], traj[:, 1], color=color, lw=1.4)
        ax_side.plot(traj[:, 0], traj[:, 2], color=color, lw=1.4)
        if outcome == "crash":
            ax_top.plot(traj[-1, 0], traj[-1, 1], "x", color=color, ms=8)
            ax_side.plot(traj[-1, 0], traj[-1, 2], "x", color=color, ms=8)
    fig.suptitle(title or scene.name)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
