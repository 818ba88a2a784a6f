"""Variant III with and without the limb turn before the joint-limited stage (`solvers.vector.swivel`), per task.

    python examples/limb_turn.py --robot talos --task pick_object --trials 30
    python examples/limb_turn.py --robot coman --trials 100 --modes none,nearest,mirror

For each task, the random starts 0 .. trials-1 are solved by one problem per mode ("none": stage II's posture as
it is; "nearest", the default; "mirror": `PostureProblem(limb_turn=...)`); printed per mode: solved starts, the
starts that reach the best objective of the task (over every mode, within 1e-4), median iterations, median time
[ms], and over the starts the turn touched (the same in every mode that turns): failures, best-optimum starts
and median iterations without the turn and with it; then the seeds it touched.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from solvers import PostureProblem, canonical_task, canonical_task_names
from solvers.robots.catalog import load_robot
from solvers.vector.swivel import turn_into_range


def run_mode(robot: Any, task: Any, mode: str, trials: int) -> list[dict[str, Any]]:
    """One row per start: success, iterations, objective, time [s] and the limbs turned."""
    pb = PostureProblem(robot, task, "III", limb_turn=None if mode == "none" else mode)  # type: ignore[arg-type]
    turned: list[list[str]] = []

    def recorded(
        nlp: Any, rob: Any, x: np.ndarray, p: np.ndarray, m: Any, score: Callable[[np.ndarray], float] | None = None
    ) -> tuple[np.ndarray, list[Any]]:
        x, turns = turn_into_range(nlp, rob, x, p, m, score=score)
        turned.append([t.limb for t in turns])
        return x, turns

    pb.formulation = dataclasses.replace(pb.formulation, turn_into_range=recorded)
    rows = []
    for seed in range(trials):
        turned.clear()
        t0 = time.perf_counter()
        sol = pb.solve(seed=seed)
        elapsed = time.perf_counter() - t0
        limbs = [n for t in turned for n in t]
        rows.append({"ok": sol.success, "it": sol.iterations, "obj": sol.objective, "t": elapsed, "turned": limbs})
    return rows


def report(name: str, runs: dict[str, list[dict[str, Any]]]) -> None:
    best = min((r["obj"] for rows in runs.values() for r in rows if r["ok"]), default=np.nan)
    base = runs.get("none")
    touched = sorted({i for rows in runs.values() for i, r in enumerate(rows) if r["turned"]})
    for mode, rows in runs.items():
        at_best = [r["ok"] and abs(r["obj"] - best) < 1e-4 for r in rows]
        line = (
            f"{name:15s} {mode:8s} solved {sum(r['ok'] for r in rows):3d}/{len(rows)}  best {sum(at_best):3d}  "
            f"median it {np.median([r['it'] for r in rows]):5.1f}  "
            f"median ms {1e3 * np.median([r['t'] for r in rows]):6.1f}"
        )
        if touched and base is not None and mode != "none":
            fails = [sum(not x[i]["ok"] for i in touched) for x in (base, rows)]
            bests = [sum(x[i]["ok"] and abs(x[i]["obj"] - best) < 1e-4 for i in touched) for x in (base, rows)]
            its = [np.median([x[i]["it"] for i in touched]) for x in (base, rows)]
            line += (
                f"  | {len(touched)} turned: failed {fails[0]} -> {fails[1]}, best {bests[0]} -> {bests[1]}, "
                f"median it {its[0]:.0f} -> {its[1]:.0f}"
            )
        print(line, flush=True)
    if touched:
        print(f"{name:15s} turned seeds: {touched}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robot", default="coman", help="coman, g1, talos or a URDF path")
    ap.add_argument("--task", action="append", help="canonical task (repeat; default: all six)")
    ap.add_argument("--trials", type=int, default=30, help="random starts 0 .. trials-1 per task")
    ap.add_argument("--modes", default="none,nearest,mirror", help="comma-separated: none, nearest, mirror")
    args = ap.parse_args()
    robot = load_robot(args.robot)
    for name in args.task or canonical_task_names():
        task = canonical_task(name, robot)
        report(name, {m: run_mode(robot, task, m, args.trials) for m in args.modes.split(",")})


if __name__ == "__main__":
    main()
