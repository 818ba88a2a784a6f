"""Matplotlib 3D stick figures of postures (the envs' `render_mode="rgb_array"` and `mol-env plot`).

Everything is drawn from a `Solution` alone, so a solution file needs no robot model to be drawn.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from solvers.robots.model import LIMB_NAMES
from solvers.solution import Solution

LIMB_COLORS = {"rleg": "tab:red", "lleg": "tab:blue", "rarm": "tab:orange", "larm": "tab:cyan"}
FORCE_SCALE = 0.3  # arrow length [m] per body weight
POINT_PATCH = 0.06  # half-size [m] of the square drawn for a point contact's surface


def draw_posture(ax: plt.Axes, sol: Solution, title: str | None = None) -> None:
    """Draw torso, segments, joints, contact surfaces, force arrows, reach targets and the CoM on `ax`."""
    weight = sol.total_mass * float(np.linalg.norm(sol.gravity))
    roots = {n: sol.limbs[n].joints[0] for n in LIMB_NAMES}
    torso = np.array([roots["rleg"], roots["lleg"], roots["larm"], roots["rarm"]])
    ax.add_collection3d(Poly3DCollection([torso], facecolor="0.75", edgecolor="0.3", alpha=0.6))
    head = 0.5 * (roots["rarm"] + roots["larm"]) + 0.12 * sol.torso_frame[2]
    neck = 0.5 * (roots["rarm"] + roots["larm"])
    ax.plot(*np.stack([neck, head]).T, color="0.3", lw=2)
    ax.scatter(*head, s=120, color="0.6", edgecolor="0.3")
    pts = [torso, head[None]]
    for n in LIMB_NAMES:
        ls = sol.limbs[n]
        line = ls.joints if ls.ankle is None else np.insert(ls.joints, 2, ls.ankle, axis=0)  # a sole's ankle
        ax.plot(*line.T, color=LIMB_COLORS[n], lw=3, marker="o", ms=4)
        pts.append(ls.joints)
        if ls.mode == "contact" and ls.surface_frame is not None and ls.target is not None:
            nx, ny, _ = ls.surface_frame
            h = ls.patch_half_width if ls.contact_type == "patch" else POINT_PATCH
            h = max(h, POINT_PATCH) * 1.6
            sq = [ls.target + h * (a * nx + b * ny) for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
            ax.add_collection3d(Poly3DCollection([sq], facecolor="tab:green", alpha=0.25, edgecolor="tab:green"))
            f = ls.force / weight * FORCE_SCALE
            ax.quiver(*ls.joints[2], *f, color="tab:purple", lw=1.5, arrow_length_ratio=0.2)
            pts.append(np.stack(sq))
        elif ls.mode == "reach" and ls.target is not None:
            ax.scatter(*ls.target, s=80, facecolor="none", edgecolor="tab:green", lw=2)
    com = sol.com
    ax.scatter(*com, marker="*", s=120, color="k")
    ax.plot([com[0], com[0]], [com[1], com[1]], [com[2], 0.0], "k:", lw=1)
    allp = np.vstack(pts)
    centre = 0.5 * (allp.max(axis=0) + allp.min(axis=0))
    half = 0.5 * float(np.max(allp.max(axis=0) - allp.min(axis=0))) + 0.05
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(max(0.0, centre[2] - half) - 0.02, max(0.0, centre[2] - half) + 2 * half)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=18, azim=-60)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    status = "ok" if sol.success else f"FAILED: {sol.status}"
    ax.set_title(title or f"{sol.task} ({sol.variant}, {status})", fontsize=9)


def posture_rgb_array(sol: Solution, size: tuple[int, int] = (480, 480), title: str | None = None) -> np.ndarray:
    """The posture drawn as an RGB image, a uint8 array of shape (height, width, 3)."""
    dpi = 100
    fig = plt.figure(figsize=(size[0] / dpi, size[1] / dpi), dpi=dpi)
    try:
        draw_posture(fig.add_subplot(projection="3d"), sol, title)
        fig.canvas.draw()
        rgba = np.asarray(fig.canvas.buffer_rgba())
        return np.ascontiguousarray(rgba[:, :, :3])
    finally:
        plt.close(fig)
