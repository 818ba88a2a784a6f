"""Starts of the joint-space model: random starts drawn to match the vector model's (`solvers.vector.initial`),
and a previous solution mapped to q.

Random starts: the vector model's posture distribution, mapped to q (`solvers.joint.coordinates`):

* base b: uniform in the box around the task's targets (widened by H/2 in x and y, +H in z), as the vector model;
* torso: a uniformly random rotation (scipy's `Rotation.random`), converted to (ψ, φ, θ);
* per limb: x1 and x2 independently uniform on the unit sphere, as the vector model; the middle-joint axis is
  y1 = ±(x1 × x2)/|x1 × x2| with a random sign (the root yaw follows from it), which puts x2 exactly where the
  vector model draws it. y1 is then uniform on the circle ⟂ x1, the vector model's variant-I distribution of y1;
  only its independence of x2 cannot be matched (a 1-DOF knee keeps x2 ⟂ y1, which the vector model's start
  need not satisfy). Variants I/III use the same draw;
* contact forces, contact torques and joint moments: zero.

With joint limits (variant I, and stage I of variant III), angles are bounds, and IPOPT starts inside its
bounds (it would move a start outside them to the nearest bound plus `bound_push`). A start is therefore put
into the ranges explicitly (`into_bounds`): each angle is first shifted by the multiple of 2π that brings it
nearest its range (the same posture), then clipped into it. The vector model's variant-I start does lie outside
the ranges (they are general inequality constraints there); clipping is how the same posture draw becomes a
start of the bounded problem, and it moves the draw only where it violates a range.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from solvers.joint.coordinates import BASE_EULER, JOINT_ORDER, N_BASE, N_Q, coordinates_from_vectors
from solvers.nlp.base import PostureNLP
from solvers.nlp.initial import base_box, put_limb_wrenches, random_unit
from solvers.robots.kinematics import root_and_middle_angles, solution_middle_axis
from solvers.robots.model import LIMB_NAMES, RobotModel
from solvers.solution import Solution
from solvers.tasks.task import Task
from solvers.vectors import cross3


def into_bounds(nlp: PostureNLP, x: np.ndarray) -> np.ndarray:
    """`x` with its joint angles moved into `nlp`'s bounds: shifted by a multiple of 2π to the representative
    nearest the range, then clipped. A copy; unchanged when `nlp` has no joint limits."""
    x = np.array(x, dtype=float)
    if not nlp.joint_limits:
        return x
    sl = slice(nlp.variables["q"].start + N_BASE, nlp.variables["q"].start + N_Q)
    lo, hi = nlp.lbx[sl], nlp.ubx[sl]
    a = x[sl]
    centre = (lo + hi) / 2
    a = a - 2 * math.pi * np.round((a - centre) / (2 * math.pi))  # now within π of the range's centre
    x[sl] = np.clip(a, lo, hi)
    return x


def random_joint_guess(nlp: PostureNLP, robot: RobotModel, task: Task, rng: np.random.Generator) -> np.ndarray:
    """A random start of the joint-space NLP (distribution in the module docstring), normalised; inside the
    joint ranges when `nlp` has joint limits."""
    H = robot.height
    V = nlp.variables
    x = np.zeros(V.size)
    lo, hi = base_box(robot, task)
    base = rng.uniform(lo, hi) / H
    R = Rotation.random(random_state=rng).as_matrix()
    limbs = {}
    for n in LIMB_NAMES:
        x1, x2 = random_unit(rng), random_unit(rng)
        y1 = cross3(x1, x2)
        if np.linalg.norm(y1) < 1e-9:  # parallel: any axis ⟂ x1
            y1 = cross3(x1, random_unit(rng))
        y1 = y1 / np.linalg.norm(y1) * (1.0 if rng.random() < 0.5 else -1.0)
        limbs[n] = (x1, y1, x2)
    orders = {n: robot.limbs[n].root for n in LIMB_NAMES}
    q = np.concatenate([base, coordinates_from_vectors(R.T, limbs, orders)])
    V.put(x, "q", q)
    return into_bounds(nlp, x)


def joint_vector_from_solution(nlp: PostureNLP, robot: RobotModel, sol: Solution, keep_axes: bool) -> np.ndarray:
    """Normalised vector of the joint-space `nlp` holding the posture, forces and torques of `sol` (either model).

    The knee/elbow axis y1 of each limb is `sol`'s own when `keep_axes` and `sol` has one; otherwise it is
    reconstructed from x1, x2 as for the vector model (`solvers.robots.kinematics.middle_axis`: the candidate that
    leaves the ranges least), so that stage I of variant III starts both models from the same posture. The
    middle angle is that of x2's projection on the plane ⟂ y1. Angles are put into the bounds (`into_bounds`).
    """
    H = robot.height
    V = nlp.variables
    x = np.zeros(V.size)
    E = sol.torso_frame
    q = [*(sol.base / H), *Rotation.from_matrix(E.T).as_euler(BASE_EULER)]
    for n in LIMB_NAMES:
        ls = sol.limbs[n]
        x1, x2 = ls.directions
        y1 = solution_middle_axis(E, x1, x2, robot.limbs[n], ls.middle_axis if keep_axes else None)
        angles = root_and_middle_angles(E, x1, y1, x2, robot.limbs[n].root)
        q += [angles[j] for j in JOINT_ORDER]
        put_limb_wrenches(nlp, x, n, ls, robot)
    V.put(x, "q", np.array(q))
    return into_bounds(nlp, x)
