"""The tables of docs/robots-lumped.md and docs/robots-gap.md: the six canonical tasks on robots lumped from their
URDF, mapped back onto the original file, and held on flat ground in PyBullet. Needs the `robots` extra.

    python examples/urdf_robots.py g1 talos          # about a minute per robot
"""

import math
import sys

import numpy as np

from eval.verify.original_hold import hold_on_original
from solvers import PostureProblem, canonical_task, canonical_task_names
from solvers.robots import load_urdf_robot
from solvers.robots.posture import real_posture, real_statics


def solve(lumped, task: str, torque_limits: bool = False):
    problem = PostureProblem(lumped.model, canonical_task(task), variant="III", torque_limits=torque_limits)
    return problem.solve(seed=0)


def effort_ratio(lumped, torques: dict[str, float]) -> str:
    effort = {j.name: j.effort for info in lumped.limbs.values() for j in info.joints}
    worst = max(effort, key=lambda n: abs(torques[n]) / effort[n])
    return f"{worst} {abs(torques[worst]) / effort[worst]:.2f}"


def main(robots: list[str]) -> None:
    print(
        "| robot | task | solved, iterations | with torque limits | contact error [mm] | CoM shift [mm] "
        "| base moment left [N·m] | highest real torque / limit | flat-ground hold: drift [mm], rotation [deg], "
        "PD share [%] |"
    )
    print("|---" * 9 + "|")
    for name in robots:
        lumped = load_urdf_robot(name)
        for task in canonical_task_names():
            sol = solve(lumped, task)
            limited = solve(lumped, task, torque_limits=True)
            placed = real_posture(lumped, sol, place_contacts=True)
            statics = real_statics(lumped, sol, placed)
            contacts = [placed.point_gaps[n][1] for n, ls in sol.limbs.items() if ls.mode == "contact"]
            on_ground = all(
                abs(ls.joints[2][2]) < 1e-6 and ls.surface_frame[2][2] > 1 - 1e-9
                for ls in sol.limbs.values()
                if ls.mode == "contact"
            )
            hold = "off-ground contacts: not simulated yet"
            if on_ground:
                h = hold_on_original(lumped, sol)
                hold = f"{1000 * h.drift_m:.1f}, {math.degrees(h.rotation_rad):.2f}, {100 * h.pd_share:.1f}"
            print(
                f"| {name} | {task} | {sol.success}, {sol.iterations} | {limited.success}, {limited.iterations} "
                f"| {1000 * max(contacts):.2f} | {1000 * placed.com_shift:.1f} "
                f"| {np.linalg.norm(statics.base_moment):.2f} | {effort_ratio(lumped, statics.torques)} | {hold} |",
                flush=True,
            )


if __name__ == "__main__":
    main(sys.argv[1:] or ["g1", "talos"])
