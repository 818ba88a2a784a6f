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

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from solvers.nlp.base import PostureNLP
from solvers.nlp.initial import base_box, put_limb_wrenches
from solvers.nlp.layout import BlockLayout
from solvers.robots.kinematics import solution_middle_axis
from solvers.robots.model import LIMB_NAMES, RobotModel
from solvers.solution import Solution
from solvers.tasks.task import Task
from solvers.vectors import cross3, cross_rows


def random_initial_guess(nlp: PostureNLP, robot: RobotModel, task: Task, rng: np.random.Generator) -> np.ndarray:
    """A random start (distribution in the module docstring), normalised. The segment vectors (and knee/elbow
    axes) of all limbs are drawn in one call, in the order of one draw per vector (x1, x2, y1 of each limb in
    turn), so the numbers are those of drawing them one by one."""
    V = nlp.variables
    rows = _start_rows(V)
    x = np.zeros(V.size)
    lo, hi = base_box(robot, task)
    x[rows.b] = rng.uniform(lo, hi) / robot.height
    R = Rotation.random(random_state=rng).as_matrix()
    for i, cols in enumerate(rows.e):
        x[cols] = R[:, i]
    per_limb = 3 if rows.y1 is not None else 2
    u = rng.normal(size=(len(LIMB_NAMES), per_limb, 3))
    u /= np.linalg.norm(u, axis=2, keepdims=True)
    x1 = u[:, 0]
    x[rows.x1], x[rows.x2] = x1, u[:, 1]
    if rows.y1 is not None and rows.z1 is not None:
        y = u[:, 2] - x1 * np.sum(u[:, 2] * x1, axis=1, keepdims=True)
        y /= np.linalg.norm(y, axis=1, keepdims=True)
        x[rows.y1], x[rows.z1] = y, cross_rows(x1, y)
    return x


@dataclass(frozen=True)
class _StartRows:
    """The entries of a layout's blocks that a random start fills: b, e1..e3, and per limb (rows in
    `LIMB_NAMES` order) x1, x2 and, where every limb has them, y1, z1."""

    b: np.ndarray
    e: tuple[np.ndarray, np.ndarray, np.ndarray]
    x1: np.ndarray
    x2: np.ndarray
    y1: np.ndarray | None
    z1: np.ndarray | None


def _start_rows(V: BlockLayout) -> _StartRows:
    """`V`'s `_StartRows`, computed once per layout (`BlockLayout.memo`)."""
    return V.memo("random_start", _build_start_rows)


def _build_start_rows(V: BlockLayout) -> _StartRows:
    def limbs(short: str) -> np.ndarray:
        return np.stack([V.rows(f"{n}.{short}") for n in LIMB_NAMES])

    with_axes = all(f"{n}.y1" in V for n in LIMB_NAMES)
    if not with_axes and any(f"{n}.y1" in V for n in LIMB_NAMES):
        raise ValueError("a layout with knee/elbow axes on some limbs only")
    return _StartRows(
        V.rows("b"),
        (V.rows("e1"), V.rows("e2"), V.rows("e3")),
        limbs("x1"),
        limbs("x2"),
        limbs("y1") if with_axes else None,
        limbs("z1") if with_axes else None,
    )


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
