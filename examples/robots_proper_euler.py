"""The Talos shoulder read in its proper Euler order yaw-roll-yaw (docs/robots-proper-euler.md). Needs the `robots`
extra.

    python examples/robots_proper_euler.py          # about a minute

* ranges: real root joint angles drawn uniformly over the URDF ranges of arm_1..arm_3; the share whose model
  angles (read in the limb's `root`, `Limb.root`) leave the model's ranges;
* rows: the same postures (with an elbow angle in range) on the vector NLP's own limit rows; the share a row
  rejects (the wide sector's smoothing at its bounds, `solvers.nlp.angles.wide_sector`);
* solves: variant III from 20 random starts per canonical task: success, median iterations, and the smallest
  |β| (arm_2) of the two arms at the optimum (0: the singular configuration, the arm along the torso's z);
* singular: each task's optimum (seed 0) with its free arms put at β = 0 exactly (hanging in their reference
  frame, elbow straight), then at 1e-6 and 0.05 rad, solved from there: status, iterations, objective.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from scipy.spatial.transform import Rotation

from solvers import PostureProblem, canonical_task
from solvers.robots import load_urdf_robot
from solvers.robots.euler import order_keys, root_frame
from solvers.robots.geometry import rotations
from solvers.robots.kinematics import root_and_middle_angles
from solvers.robots.posture import model_frame
from solvers.vector.nlp import build_posture_nlp

SAMPLES = 2000
TASKS = ("quadruped_sym", "quadruped_asym", "standing", "single_support", "pick_object", "stairs_walls")


def ranges_reject(info, limb, rng: np.random.Generator) -> float:
    L0 = model_frame(info.reference_angles, limb.root)
    x0, y0 = -L0[:, 2], L0[:, 1]
    out = 0
    for _ in range(SAMPLES):
        R = np.eye(3)
        for j in info.joints[:3]:
            R = R @ rotations(np.asarray(j.axis), np.array([rng.uniform(*j.urdf_range) - j.reference]))[0]
        got = root_and_middle_angles(np.eye(3), R @ x0, R @ y0, R @ x0, limb.root)
        out += any(not limb.ranges[k].contains(got[k]) for k in order_keys(limb.root_order))
    return out / SAMPLES


def rows_reject(robot, info, limb, rng: np.random.Generator) -> float:
    nlp = build_posture_nlp(robot, canonical_task("standing", robot), joint_limits=True)
    g = ca.Function("g", [nlp.w, nlp.p], [nlp.g])
    blocks = [sl for name, sl in nlp.constraints.blocks.items() if name.startswith(f"{limb.name}.root_")]
    blocks.append(nlp.constraints.blocks[f"{limb.name}.middle"])
    torso, V = Rotation.random(random_state=2).as_matrix().T, nlp.variables
    out = 0
    for _ in range(SAMPLES):
        x = np.zeros(V.size)
        for i in range(3):
            V.put(x, f"e{i + 1}", torso[i])
        keys = order_keys(limb.root_order)
        angles = {k: rng.uniform(*j.urdf_range) for k, j in zip(keys, info.joints[:3], strict=True)}
        theta = rng.uniform(limb.middle.lower, limb.middle.upper)
        B = torso.T @ root_frame(angles, limb.root)
        z1, y1, x1 = B[:, 0], B[:, 1], -B[:, 2]
        for block, v in (("x1", x1), ("x2", np.cos(theta) * x1 - np.sin(theta) * z1), ("y1", y1), ("z1", z1)):
            V.put(x, f"{limb.name}.{block}", v)
        values = np.asarray(g(x, np.zeros(nlp.p.numel()))).ravel()
        out += any(np.any(values[sl] < nlp.lbg[sl] - 1e-9) or np.any(values[sl] > nlp.ubg[sl] + 1e-9) for sl in blocks)
    return out / SAMPLES


def main() -> None:
    lumped = load_urdf_robot("talos")
    for name in ("larm", "rarm"):
        info, limb = lumped.limbs[name], lumped.model.limbs[name]
        a = ranges_reject(info, limb, np.random.default_rng(0))
        b = rows_reject(lumped.model, info, limb, np.random.default_rng(0))
        print(f"{name} {'-'.join(limb.root_order)}: ranges reject {a * 100:.1f} %, NLP rows reject {b * 100:.2f} %")
    robot = lumped.model
    for task in TASKS:
        t = canonical_task(task, robot)
        sols = [PostureProblem(robot, t, variant="III").solve(seed=s) for s in range(20)]
        ok = [s for s in sols if s.success]
        beta = [min(abs(s.limbs[n].joint_angles["root_roll"]) for n in ("rarm", "larm")) for s in ok]
        its = np.median([s.iterations for s in sols])
        print(f"{task:15s} success {len(ok)}/20, median iterations {its:.0f}, min |beta| {np.degrees(min(beta)):.2f}°")
    singular_starts(robot)


def singular_starts(robot) -> None:
    for task in ("standing", "single_support", "pick_object"):
        pb = PostureProblem(robot, canonical_task(task, robot), variant="III")
        sol, V = pb.solve(seed=0), pb.stages[1].nlp.variables
        free = [n for n in ("rarm", "larm") if f"{n}.task" not in pb.stages[1].nlp.constraints.blocks]
        for beta in (0.0, 1e-6, 0.05):
            x = np.array(sol.x, dtype=float)
            E = np.stack([V.get(x, f"e{i}") for i in (1, 2, 3)])
            for n in free:
                limb = robot.limbs[n]
                B = E.T @ root_frame(
                    {"root_yaw": 0.0, "root_roll": limb.root.branch * beta, "root_pitch": 0.0}, limb.root
                )
                for block, v in (("x1", -B[:, 2]), ("x2", -B[:, 2]), ("y1", B[:, 1]), ("z1", B[:, 0])):
                    V.put(x, f"{n}.{block}", v)
            s = pb.solve(init=x)
            print(
                f"{task:15s} {'/'.join(free)} at beta {beta:g}: {s.status}, {s.iterations} iterations, objective "
                f"{s.objective:.6f} (seed 0: {sol.objective:.6f})"
            )


if __name__ == "__main__":
    main()
