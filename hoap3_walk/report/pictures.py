"""Pictures of a walk: footprints over the planned path, its channel and the obstacles; CoP traces."""

from __future__ import annotations

import numpy as np

from hoap3_walk.gait.footsteps import FOOT_LENGTH, FOOT_WIDTH, Footstep, foot_centre


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def draw_footprints(world, plan, landed: list[Footstep], base_track: np.ndarray, clearance: float, out: str,
                    title: str = "") -> None:
    """Landed footprints (left red, right green) over the path, its channel, the disc swept along it, obstacles."""
    plt = _pyplot()
    from matplotlib.collections import PolyCollection
    from matplotlib.patches import Polygon as PolygonPatch
    from shapely.geometry import LineString

    figure, axis = plt.subplots(figsize=(10, 7.5))
    xmin, ymin, xmax, ymax = world.bounds
    axis.add_patch(plt.Rectangle((xmin, ymin), xmax - xmin, ymax - ymin, fill=False, lw=2, color="k"))
    axis.add_collection(PolyCollection(world.footprints(), facecolor="0.45", edgecolor="k", lw=0.8, zorder=3))
    if plan is not None and plan.mesh is not None and plan.channel:
        triangles = plan.mesh.vertices[plan.mesh.triangles]
        axis.add_collection(PolyCollection(triangles[plan.channel], facecolor="#dbe9f7", edgecolor="#9bbce0",
                                           lw=0.5, zorder=1))
    if plan is not None and plan.ok:
        swept = LineString(plan.path).buffer(clearance, quad_segs=16)
        for geometry in getattr(swept, "geoms", [swept]):
            axis.fill(*geometry.exterior.xy, color="#f2a541", alpha=0.25, lw=0, zorder=2)
        axis.plot(plan.path[:, 0], plan.path[:, 1], "-", color="#c0392b", lw=1.5, zorder=4,
                  label=f"planned path (clearance {clearance:.2f} m)")
    for step in landed:
        centre = foot_centre(step.side, step.pose)
        corners = [centre.compose(type(centre)(sx * FOOT_LENGTH / 2, sy * FOOT_WIDTH / 2, 0.0))
                   for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1))]
        colour = "#d62728" if step.side == "l" else "#2ca02c"
        axis.add_patch(PolygonPatch([(c.x, c.y) for c in corners], closed=True, facecolor=colour, alpha=0.45,
                                    edgecolor=colour, lw=0.6, zorder=5))
    if len(base_track):
        axis.plot(base_track[:, 0], base_track[:, 1], "-", color="#1f77b4", lw=0.8, zorder=6,
                  label="base_link (tracking)")
    axis.plot([], [], "s", color="#d62728", alpha=0.5, label="left footprints")
    axis.plot([], [], "s", color="#2ca02c", alpha=0.5, label="right footprints")
    axis.set_aspect("equal")
    axis.set_xlim(xmin - 0.1, xmax + 0.1)
    axis.set_ylim(ymin - 0.1, ymax + 0.1)
    axis.set_xlabel("x (m)")
    axis.set_ylabel("y (m)")
    axis.legend(loc="upper left", fontsize=8)
    axis.set_title(title or "footprints over the planned path and its channel", fontsize=10)
    figure.tight_layout()
    figure.savefig(out, dpi=110)
    plt.close(figure)


def draw_cop(times: np.ndarray, cop: np.ndarray, reference: np.ndarray, out: str) -> None:
    """Measured CoP and its reference over time, x and y (m, map)."""
    plt = _pyplot()
    figure, axes = plt.subplots(2, 1, figsize=(11, 6), sharex=True)
    for k, (axis, name) in enumerate(zip(axes, ("x", "y"), strict=True)):
        if len(reference):
            axis.plot(reference[:, 0], reference[:, k + 1], "k--", lw=1, label="reference (ZMP plan)")
        if len(cop):
            axis.plot(times, cop[:, k], color="tab:blue", lw=0.7, label="measured CoP (8 FSRs)")
        axis.set_ylabel(f"{name} (m, map)")
        axis.grid(alpha=0.3)
        axis.legend(fontsize=8, loc="upper left")
    axes[-1].set_xlabel("simulated time (s)")
    figure.suptitle("Centre of pressure during the walk")
    figure.tight_layout()
    figure.savefig(out, dpi=110)
    plt.close(figure)
