"""Solves with and without torque limits, per robot and canonical task (docs/robots.md, "Per-joint torque limits").
Needs the `robots` extra for g1 and talos.

    python examples/robots_torque_limits.py coman g1 talos --seeds 10     # about a minute per robot

Variant III from random starts (seeds 0 … n−1), the tasks in each robot's dimensions, each robot with its URDF's
per-joint efforts (`load_robot(..., joint_efforts=True)`; coman() has none: each joint takes 40 N·m). For
`torque_limits` False, True ("limb") and "joints": solves that succeed, median IPOPT iterations and solve time
of the successes, and for False the highest per-joint |τ| / effort of the model at its seed-0 optimum (which
joint, how far over).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from solvers import PostureProblem, canonical_task, canonical_task_names
from solvers.nlp.joint_torques import joint_torques
from solvers.robots import load_robot
from solvers.robots.kinematics import solution_middle_axis
from solvers.robots.model import LIMB_NAMES

MODES = {"off": False, "limb": True, "joints": "joints"}


def worst_ratio(robot, sol) -> tuple[str, float]:
    """(limb.joint, |τ| / effort) of the most loaded joint of `sol` in the model."""
    best = ("", 0.0)
    for n in LIMB_NAMES:
        limb, ls = robot.limbs[n], sol.limbs[n]
        x1, x2 = ls.directions
        y1 = solution_middle_axis(sol.torso_frame, x1, x2, limb, ls.middle_axis)
        for key, tau in joint_torques(limb, tuple(sol.torso_frame), x1, y1, *ls.joint_torques).items():
            ratio = abs(tau) / limb.joint_effort(key)
            if ratio > best[1]:
                best = (f"{n}.{key}", ratio)
    return best


def row(robot, name: str, seeds: int) -> str:
    task = canonical_task(name, robot)
    cells = []
    joint, ratio = "(seed 0 failed)", float("nan")
    for mode, value in MODES.items():
        problem = PostureProblem(robot, task, variant="III", torque_limits=value)
        its, times, statuses = [], [], []
        for seed in range(seeds):
            t0 = time.perf_counter()
            sol = problem.solve(seed=seed)
            dt = time.perf_counter() - t0
            statuses.append(sol.status)
            if sol.success:
                its.append(sol.iterations)
                times.append(dt * 1e3)
            if mode == "off" and seed == 0 and sol.success:
                joint, ratio = worst_ratio(robot, sol)
        med = f"{np.median(its):.0f} it, {np.median(times):.0f} ms" if its else "-"
        fails = sorted({s for s in statuses if s != "Solve_Succeeded"})
        cells.append(f"{len(its)}/{seeds} ({med}){' ' + ','.join(fails) if fails else ''}")
    return f"| {robot.name} | {name} | {joint} {ratio:.2f} | " + " | ".join(cells) + " |"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("robots", nargs="+", help="coman, g1, talos or a URDF path")
    ap.add_argument("--seeds", type=int, default=10, help="random starts per task and mode")
    args = ap.parse_args()
    print("| robot | task | model's highest |τ|/effort, no limits | off | limb | joints |")
    print("|---|---|---|---|---|---|")
    for name in args.robots:
        robot = load_robot(name, joint_efforts=True)
        for task in canonical_task_names():
            print(row(robot, task, args.seeds), flush=True)


if __name__ == "__main__":
    main()
