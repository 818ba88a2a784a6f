"""The main job end to end on the six canonical tasks: each solved from the paper's random start and from the
shipped learned start (`init="learned"`), side by side (IPOPT iterations and IPOPT's own time).

    sols = solve_learned_vs_random(coman(), canonical_task_names(), "III", seed=0, out=Path("out"))

Writes OUT/demo.json (per task and start: status, objective, iterations, time [s], start) and
OUT/learned_vs_random.png (iterations and time per task, both starts); returns the learned solutions.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import typer

from solvers import PostureProblem, canonical_task
from solvers.atomic import atomic_path, write_text_atomic
from solvers.robots.model import RobotModel
from solvers.solution import Solution

DEMO_SCHEMA = "mol_env.demo/1"


def _row(sol: Solution) -> dict[str, Any]:
    return {
        "status": sol.status,
        "success": bool(sol.success),
        "objective": float(sol.objective),
        "iterations": int(sol.iterations),
        "ipopt_time_s": sol.ipopt_time_s,
        "start": sol.start,
    }


def solve_learned_vs_random(
    robot: RobotModel, names: Sequence[str], variant: str, seed: int, out: Path
) -> dict[str, Solution]:
    rows: dict[str, dict[str, Any]] = {}
    learned: dict[str, Solution] = {}
    typer.echo(f"{'task':16s} {'random start':>24s}   {'learned start':>24s}   same optimum")
    for name in names:
        problem = PostureProblem(robot, canonical_task(name), variant=variant)  # type: ignore[arg-type]
        rnd = problem.solve(seed=seed)
        lrn = problem.solve(init="learned", seed=seed)
        learned[name] = lrn
        same = rnd.success and lrn.success and abs(rnd.objective - lrn.objective) < 1e-5
        rows[name] = {"random": _row(rnd), "learned": _row(lrn), "same_optimum": bool(same)}
        typer.echo(
            f"{name:16s} {rnd.iterations:5d} it {1e3 * rnd.ipopt_time_s:7.1f} ms {'ok' if rnd.success else 'FAIL':>4s}"
            f"   {lrn.iterations:5d} it {1e3 * lrn.ipopt_time_s:7.1f} ms {'ok' if lrn.success else 'FAIL':>4s}"
            f"   {'yes' if same else 'no'}  ({lrn.start})"
        )
    totals = {k: sum(r[k]["iterations"] for r in rows.values()) for k in ("random", "learned")}
    times = {k: sum(r[k]["ipopt_time_s"] for r in rows.values()) for k in ("random", "learned")}
    typer.echo(
        f"{'total':16s} {totals['random']:5d} it {1e3 * times['random']:7.1f} ms"
        f"        {totals['learned']:5d} it {1e3 * times['learned']:7.1f} ms"
        f"   ({totals['random'] / max(totals['learned'], 1):.1f}x fewer iterations)"
    )
    write_text_atomic(out / "demo.json", json.dumps({"schema": DEMO_SCHEMA, "variant": variant, "seed": seed,
                                                     "tasks": rows}, indent=2))  # fmt: skip
    _plot(rows, out / "learned_vs_random.png")
    return learned


def _plot(rows: dict[str, dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(rows)
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.6))
    for ax, key, scale, label in (
        (axes[0], "iterations", 1.0, "IPOPT iterations"),
        (axes[1], "ipopt_time_s", 1e3, "IPOPT time [ms]"),
    ):
        for k, start in enumerate(("random", "learned")):
            vals = [scale * rows[n][start][key] for n in names]
            ax.bar(np.arange(len(names)) + 0.4 * k, vals, 0.4, label=f"{start} start")
        ax.set_xticks(np.arange(len(names)) + 0.2, names, rotation=20)
        ax.set_ylabel(label)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend()
    fig.suptitle("The six canonical tasks (variant III): random vs learned start")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=120)
    plt.close(fig)
