"""Random starts of the joint-space model, drawn to match the vector model's (`solvers.vector.initial`).

The same posture distribution, mapped to q (`solvers.joint.coordinates.coordinates_from_vectors`):

* base b: uniform in the box around the task's targets (widened by H/2 in x and y, +H in z), as the vector model;
* torso: a uniformly random rotation (scipy's `Rotation.random`), converted to (ψ, φ, θ);
* per limb: x1 and x2 independently uniform on the unit sphere, as the vector model; the middle-joint axis is
  y1 = ±(x1 × x2)/|x1 × x2| with a random sign (the root yaw follows from it), which puts x2 exactly where the
  vector model draws it;
* contact forces, contact torques and joint moments: zero.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from solvers.joint.coordinates import coordinates_from_vectors
from solvers.robot import LIMB_NAMES, RobotModel
from solvers.tasks import Task
from solvers.vector.nlp import PostureNLP


def _unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def random_joint_guess(nlp: PostureNLP, robot: RobotModel, task: Task, rng: np.random.Generator) -> np.ndarray:
    """A random start of the joint-space NLP (distribution in the module docstring), normalised."""
    H = robot.height
    V = nlp.variables
    x = np.zeros(V.size)
    pts = np.array([task.limbs[n].point for n in LIMB_NAMES if task.limbs[n].mode != "free"])
    lo = pts.min(axis=0) - np.array([H / 2, H / 2, 0.0])
    hi = pts.max(axis=0) + np.array([H / 2, H / 2, H])
    base = rng.uniform(lo, hi) / H
    R = Rotation.random(random_state=rng).as_matrix()
    limbs = {}
    for n in LIMB_NAMES:
        x1, x2 = _unit(rng), _unit(rng)
        y1 = np.cross(x1, x2)
        if np.linalg.norm(y1) < 1e-9:  # parallel: any axis ⟂ x1
            y1 = np.cross(x1, _unit(rng))
        y1 = y1 / np.linalg.norm(y1) * (1.0 if rng.random() < 0.5 else -1.0)
        limbs[n] = (x1, y1, x2)
    q = np.concatenate([base, coordinates_from_vectors(R.T, limbs)])
    V.put(x, "q", q)
    return x
