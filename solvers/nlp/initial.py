"""What the formulations' initial guesses share: the random draws of the paper's start and the wrench blocks of a
start taken from a previous solution (`solvers.vector.initial`, `solvers.joint.initial`)."""

from __future__ import annotations

import numpy as np

from solvers.nlp.base import PostureNLP
from solvers.robots.model import LIMB_NAMES, RobotModel
from solvers.solution import LimbSolution
from solvers.tasks.task import Task
from solvers.vectors import unit


def random_unit(rng: np.random.Generator) -> np.ndarray:
    """A unit 3-vector uniform on the sphere."""
    return unit(rng.normal(size=3))


def base_box(robot: RobotModel, task: Task) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) corners [m] of the box random starts draw the base from: the task's targets, widened by
    H/2 in x and y, and from the lowest target up to the highest target + H in z (H = body length)."""
    H = robot.height
    pts = np.array([task.limbs[n].point for n in LIMB_NAMES if task.limbs[n].mode != "free"])
    return pts.min(axis=0) - np.array([H / 2, H / 2, 0.0]), pts.max(axis=0) + np.array([H / 2, H / 2, H])


def put_limb_wrenches(nlp: PostureNLP, x: np.ndarray, name: str, ls: LimbSolution, robot: RobotModel) -> None:
    """Write limb `name`'s contact force, contact torque (in its surface frame) and joint moments from a solution
    into `x`, normalised by the weight W [N] and W·H [N·m], where `nlp` has those blocks (either formulation)."""
    V, H, W = nlp.variables, robot.height, robot.weight
    if f"{name}.F" in V:
        V.put(x, f"{name}.F", ls.force / W)
    if f"{name}.T" in V and ls.surface_frame is not None:
        V.put(x, f"{name}.T", ls.surface_frame @ ls.contact_torque / (W * H))
    if f"{name}.t1" in V:
        V.put(x, f"{name}.t1", ls.joint_torques[0] / (W * H))
        V.put(x, f"{name}.t2", ls.joint_torques[1] / (W * H))
