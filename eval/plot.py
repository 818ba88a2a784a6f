"""Posture figures written to files, in the spirit of the paper's Fig. 5 (the drawing is `mol_env.render`)."""

from __future__ import annotations

import math
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from mol_env.render import draw_posture
from solvers.atomic import atomic_path
from solvers.solution import Solution

__all__ = ["draw_posture", "plot_posture", "plot_postures"]


def _save(fig: plt.Figure, path: str | os.PathLike[str]) -> Path:
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=110, bbox_inches="tight", format=Path(path).suffix.lstrip(".") or "png")
    finally:
        plt.close(fig)
    return Path(path)


def plot_posture(sol: Solution, path: str | os.PathLike[str]) -> Path:
    """One posture to a PNG (written atomically)."""
    fig = plt.figure(figsize=(5, 5))
    draw_posture(fig.add_subplot(projection="3d"), sol)
    return _save(fig, path)


def plot_postures(solutions: dict[str, Solution], path: str | os.PathLike[str], ncols: int = 3) -> Path:
    """A grid of postures (e.g. the six canonical tasks) to a PNG."""
    n = len(solutions)
    nrows = math.ceil(n / ncols)
    fig = plt.figure(figsize=(4.2 * ncols, 4.2 * nrows))
    for k, (name, sol) in enumerate(solutions.items()):
        ok = "ok" if sol.success else "FAILED"
        draw_posture(
            fig.add_subplot(nrows, ncols, k + 1, projection="3d"),
            sol,
            f"{name} — variant {sol.variant}, {ok}, {sol.solve_time_s * 1e3:.0f} ms",
        )
    return _save(fig, path)
