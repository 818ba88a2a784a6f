"""Figures of the studies, in the spirit of the paper's Fig. 5–7: stick figures (`mol_env.render.draw_posture`) of
a few trials solved again from a study's settings (random starts and perturbations are deterministic).

* `fig5`: two trials per task (the first two seeds of the convergence study), side by side, one row per model
  and variant;
* `fig6`: the first two perturbed starts of the perturbation study, laid out as Fig. 5;
* `fig7`: the lowest optimum (`best_seed`) of each objective configuration (rows) and task (columns), in one
  variant.

Each panel's title gives the model or configuration, the variant, the seed or trial and the objective. The PNGs
are written atomically (Matplotlib's Agg backend).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from eval.study.convergence import convergence_jobs
from eval.study.objective import CONFIGS
from eval.study.perturbation import perturbation_jobs
from mol_env.render import draw_posture
from solvers import canonical_task
from solvers.atomic import atomic_path
from solvers.batch import SolveJob, solve_many
from solvers.solution import Solution

PANEL_IN = 2.3  # panel size [inch]
DPI = 72

Panel = tuple[str, Solution]


def solutions_of(
    jobs: Sequence[SolveJob], *, workers: int | None = None, backend: str = "process"
) -> dict[str | int, Solution]:
    """The `Solution` of every job, by job id (`solve_many` with the whole solution kept)."""
    records = solve_many(jobs, workers=workers, backend=backend, keep=["solution"], progress=False)  # type: ignore[arg-type]
    return {r["id"]: Solution.from_dict(r["solution"]) for r in records if "solution" in r}


def plot_grid(rows: Sequence[Sequence[Panel]], path: str | os.PathLike[str], suptitle: str = "") -> Path:
    """A grid of stick figures, one list of (title, solution) panels per row, to a PNG (atomically)."""
    ncols = max(len(r) for r in rows)
    height = PANEL_IN * len(rows) + 0.8  # [inch], with room for the title
    fig = plt.figure(figsize=(PANEL_IN * ncols, height), dpi=DPI)
    for i, row in enumerate(rows):
        for j, (title, sol) in enumerate(row):
            ax = fig.add_subplot(len(rows), ncols, i * ncols + j + 1, projection="3d")
            draw_posture(ax, sol, title)
            ax.title.set_fontsize(7)
            for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
                axis.set_ticklabels([])
                axis.label.set_visible(False)
    if suptitle:
        fig.suptitle(suptitle, fontsize=10)
    fig.subplots_adjust(left=0.01, right=0.99, bottom=0.01, top=1 - 0.8 / height, wspace=0.05, hspace=0.15)
    return save_palette_png(fig, path)


def save_palette_png(fig: plt.Figure, path: str | os.PathLike[str], colors: int = 128) -> Path:
    """`fig` as a palette PNG of at most `colors` colours (a third of the size of an RGBA PNG), written
    atomically; closes `fig`."""
    from PIL import Image

    try:
        fig.canvas.draw()
        rgb = Image.frombuffer("RGBA", fig.canvas.get_width_height(), fig.canvas.buffer_rgba()).convert("RGB")
    finally:
        plt.close(fig)
    with atomic_path(path) as tmp:
        rgb.quantize(colors=colors).save(tmp, format="PNG", optimize=True)
    return Path(path)


def _objective(sol: Solution) -> str:
    return f"f = {sol.objective:.4f}" if sol.success and math.isfinite(sol.objective) else f"FAILED: {sol.status}"


def _trial_rows(solutions: dict[str | int, Solution], settings: dict[str, Any], label: str) -> list[list[Panel]]:
    """Rows (model, variant) of panels (task, trial) from solutions with ids "model/variant/task/trial"."""
    rows = []
    for m in settings["models"]:
        for v in settings["variants"]:
            row = []
            for t in settings["tasks"]:
                for jid, sol in solutions.items():
                    mm, vv, tt, k = str(jid).split("/")
                    if (mm, vv, tt) == (m, v, t):
                        row.append((f"{m} {v} · {t} {label}{k}\n{_objective(sol)}", sol))
            rows.append(row)
    return rows


def fig5(summary: dict[str, Any], path: str | os.PathLike[str], **run: Any) -> Path:
    """Fig. 5 from a convergence summary: its first two seeds per task, model and variant."""
    s = summary["settings"]
    jobs = convergence_jobs(s["tasks"], s["models"], s["variants"], min(2, s["trials"]), s.get("seed0", 0))
    rows = _trial_rows(solutions_of(jobs, **run), s, "seed ")
    return plot_grid(rows, path, "Convergence from random starts: two seeds per task (cf. paper Fig. 5)")


def fig6(summary: dict[str, Any], path: str | os.PathLike[str], **run: Any) -> Path:
    """Fig. 6 from a perturbation summary: its first two perturbed starts per task, model and variant."""
    s = summary["settings"]
    jobs = perturbation_jobs(
        s["tasks"], s["models"], s["variants"], min(2, s["trials"]), nominal_seed=s["nominal_seed"], scale=s["scale"]
    )
    rows = _trial_rows(solutions_of(jobs, **run), s, "trial ")
    return plot_grid(rows, path, f"One nominal start perturbed by {s['scale']:.0%}: two trials (cf. paper Fig. 6)")


def fig7_jobs(summary: dict[str, Any], variant: str) -> list[SolveJob]:
    """The lowest optimum's start of each configuration and task of `variant` in an objective summary, ids
    "config/variant/task/seed"."""
    jobs = []
    for run in summary["runs"]:
        if run["variant"] != variant:
            continue
        for t, row in run["tasks"].items():
            if row["best_seed"] is not None:
                weights = CONFIGS[run["config"]][1]
                jobs.append(
                    SolveJob.make(
                        f"{run['config']}/{variant}/{t}/{row['best_seed']}",
                        canonical_task(t),
                        variant,
                        int(row["best_seed"]),
                        weights=weights,
                    )
                )
    return jobs


def fig7(
    summary: dict[str, Any],
    path: str | os.PathLike[str],
    variant: str = "III",
    solutions: dict[str | int, Solution] | None = None,
    **run: Any,
) -> Path:
    """Fig. 7 from an objective summary: one row per configuration, the lowest optimum per task; `solutions`:
    those of `fig7_jobs(summary, variant)` when solved already."""
    if solutions is None:
        solutions = solutions_of(fig7_jobs(summary, variant), **run)
    rows = []
    for c in summary["settings"]["configs"]:
        row = []
        for jid, sol in solutions.items():
            cc, _, t, seed = str(jid).split("/")
            if cc == c:
                row.append((f"{c}: {CONFIGS[c][0]}\n{t} seed {seed}, {_objective(sol)}", sol))
        rows.append(row)
    return plot_grid(rows, path, f"Objective configurations A–F, vector model, variant {variant} (cf. paper Fig. 7)")


def posture_metrics(sol: Solution) -> dict[str, float]:
    """What Fig. 7's captions talk about, of one solution: the base height [m], the RMS of the 8 Cartesian joint
    torques [N·m] and the contact-force spread (max − min) / mean of the contact force magnitudes (0: uniform)."""
    torques = np.concatenate([np.linalg.norm(ls.joint_torques, axis=1) for ls in sol.limbs.values()])
    forces = np.array([np.linalg.norm(ls.force) for ls in sol.limbs.values() if ls.mode == "contact"])
    spread = float((forces.max() - forces.min()) / forces.mean()) if forces.size and forces.mean() > 0 else 0.0
    return {
        "base_height_m": float(sol.base[2]),
        "torque_rms_nm": float(np.sqrt(np.mean(torques**2))),
        "force_spread": spread,
    }
