"""Initial guesses for the posture NLP: the paper's "totally random" starts, or a previous solution.

Random start distribution (seeded by numpy's default_rng):

* base b: uniform in the box spanned by the task's targets, widened by H/2 on every side in x and y, and
  from the lowest target up to the highest target + H in z (H = body length);
* torso frame: a uniformly random rotation (scipy's `Rotation.random`);
* every segment vector x1, x2: uniformly random on the unit sphere;
* joint-limit frames (variants I/III): y1 uniformly random orthogonal to x1, z1 = x1 × y1;
* contact forces, contact torques and joint torques: zero.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from solvers.nlp.base import PostureNLP
from solvers.nlp.initial import base_box, put_limb_wrenches, random_unit
from solvers.robots.kinematics import solution_middle_axis
from solvers.robots.model import LIMB_NAMES, RobotModel
from solvers.solution import Solution
from solvers.tasks.task import Task
from solvers.vectors import cross3


def random_initial_guess(nlp: PostureNLP, robot: RobotModel, task: Task, rng: np.random.Generator) -> np.ndarray:
    """A random start (distribution in the module docstring), normalised."""
    V = nlp.variables
    x = np.zeros(V.size)
    lo, hi = base_box(robot, task)
    V.put(x, "b", rng.uniform(lo, hi) / robot.height)
    R = Rotation.random(random_state=rng).as_matrix()
    for i in range(3):
        V.put(x, f"e{i + 1}", R[:, i])
    for n in LIMB_NAMES:
        x1 = random_unit(rng)
        V.put(x, f"{n}.x1", x1)
        V.put(x, f"{n}.x2", random_unit(rng))
        if f"{n}.y1" in V:
            y = random_unit(rng)
            y = y - x1 * (y @ x1)
            y /= np.linalg.norm(y)
            V.put(x, f"{n}.y1", y)
            V.put(x, f"{n}.z1", cross3(x1, y))
    return x


def vector_from_solution(nlp: PostureNLP, robot: RobotModel, sol: Solution, staged: bool = False) -> np.ndarray:
    """Normalised decision vector of `nlp` holding the posture, forces and torques of `sol` (`staged`, the
    previous stage's result within one variant III solve, reads the same).

    Blocks `sol` lacks are derived: torques from statics are taken from the solution's joint torques,
    the middle-joint axis from `solvers.robots.kinematics.middle_axis` when `sol` has none (variant II).
    """
    H = robot.height
    V = nlp.variables
    x = np.zeros(V.size)
    V.put(x, "b", sol.base / H)
    for i in range(3):
        V.put(x, f"e{i + 1}", sol.torso_frame[i])
    for n in LIMB_NAMES:
        ls = sol.limbs[n]
        x1, x2 = ls.directions
        V.put(x, f"{n}.x1", x1)
        V.put(x, f"{n}.x2", x2)
        put_limb_wrenches(nlp, x, n, ls, robot)
        if f"{n}.y1" in V:
            y1 = solution_middle_axis(sol.torso_frame, x1, x2, robot.limbs[n], ls.middle_axis)
            V.put(x, f"{n}.y1", y1)
            V.put(x, f"{n}.z1", cross3(x1, y1))
    return x
