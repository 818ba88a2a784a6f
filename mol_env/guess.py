"""Normalised initial guesses: an action in [-1, 1]^n ↔ the solver's first-stage decision vector.

Action layout (`guess_layout`), each entry in [-1, 1]; H is the robot's height [m], r the task's reference
point (`mol_env.encoding.reference_point`), d a block's default direction:

| block | size | decoding |
|---|---|---|
| `base` | 3 | b = r + H·(a_x/2, a_y/2, (a_z + 1)/2): up to H/2 around r, from r's height up to H above it |
| `torso.e1` | 3 | e1 ∝ (1, 0, 0) + 2a, normalised |
| `torso.e2` | 3 | e2 ∝ (0, 1, 0) + 2a, made orthogonal to e1 and normalised (Gram–Schmidt); e3 = e1 × e2 |
| `<limb>.x1`, `<limb>.x2` | 3 each | x ∝ (0, 0, −1) + 2a, normalised (rleg, lleg, rarm, larm) |
| `<limb>.F` | 3 per contact | F = a·M g, the contact force in body weights (with `forces=True` only) |

The zero action is the upright torso at H/2 above r with every segment hanging. For a stage with joint limits
(variant I) the knee/elbow axis y1 and z1 = x1 × y1 follow from the posture (`solvers.robots.kinematics.middle_axis`).
Every other variable (contact torques, joint torques, forces when `forces=False`) starts at 0, as the random
starts do. The raw vectors are projected by `mol_env.projection.project_vector`: a degenerate vector
(norm < 1e-6) falls back to its default direction. `guess_to_action` is the inverse on the posture blocks.
"""

from __future__ import annotations

import numpy as np

from mol_env.projection import DEFAULT_E1, DEFAULT_E2, HANGING, project_vector
from solvers.errors import MolEnvError
from solvers.nlp.base import PostureNLP
from solvers.nlp.layout import BlockLayout
from solvers.robots.kinematics import solution_middle_axis
from solvers.robots.model import LIMB_NAMES, RobotModel
from solvers.vectors import cross_rows


def guess_layout(nlp: PostureNLP, forces: bool = False) -> BlockLayout:
    """The action blocks for `nlp`'s task structure (see the module docstring)."""
    layout = BlockLayout()
    layout.add("base", 3)
    layout.add("torso.e1", 3)
    layout.add("torso.e2", 3)
    for n in LIMB_NAMES:
        layout.add(f"{n}.x1", 3)
        layout.add(f"{n}.x2", 3)
    if forces:
        for n in LIMB_NAMES:
            if f"{n}.F" in nlp.variables:
                layout.add(f"{n}.F", 3)
    return layout


def action_to_guess(
    action: np.ndarray, nlp: PostureNLP, robot: RobotModel, reference: np.ndarray, layout: BlockLayout
) -> np.ndarray:
    """The normalised first-stage vector of `nlp` that `action` decodes to (module docstring)."""
    a = np.asarray(action, dtype=float).reshape(-1)
    if a.shape != (layout.size,):
        raise MolEnvError(f"an action has {layout.size} numbers, got shape {np.shape(action)}")
    a = np.clip(a, -1.0, 1.0)
    H, V = robot.height, nlp.variables
    x = np.zeros(V.size)
    ab = layout.get(a, "base")
    V.put(x, "b", np.asarray(reference) / H + np.array([ab[0] / 2, ab[1] / 2, (ab[2] + 1) / 2]))
    V.put(x, "e1", DEFAULT_E1 + 2 * layout.get(a, "torso.e1"))
    V.put(x, "e2", DEFAULT_E2 + 2 * layout.get(a, "torso.e2"))
    for n in LIMB_NAMES:
        for seg in ("x1", "x2"):
            V.put(x, f"{n}.{seg}", HANGING + 2 * layout.get(a, f"{n}.{seg}"))
        if f"{n}.F" in layout:
            V.put(x, f"{n}.F", layout.get(a, f"{n}.F"))
    x = project_vector(x, V)  # unit segments, an orthonormal torso frame
    frame = np.stack([V.get(x, "e1"), V.get(x, "e2"), V.get(x, "e3")])
    for n in LIMB_NAMES:
        if f"{n}.y1" in V:  # a stage with joint limits (variant I): the knee/elbow axis from the posture
            x1, x2 = V.get(x, f"{n}.x1"), V.get(x, f"{n}.x2")
            y1 = solution_middle_axis(frame, x1, x2, robot.limbs[n], None)
            V.put(x, f"{n}.y1", y1)
            V.put(x, f"{n}.z1", cross_rows(x1[None], y1[None])[0])
    return x


def guess_to_action(
    x: np.ndarray, nlp: PostureNLP, robot: RobotModel, reference: np.ndarray, layout: BlockLayout
) -> np.ndarray:
    """The action whose decoding has the posture (and forces) of the first-stage vector `x`, clipped to [-1, 1]."""
    H, V = robot.height, nlp.variables
    a = np.zeros(layout.size)
    rb = V.get(x, "b") - np.asarray(reference) / H
    layout.put(a, "base", np.array([2 * rb[0], 2 * rb[1], 2 * rb[2] - 1]))
    layout.put(a, "torso.e1", (V.get(x, "e1") - DEFAULT_E1) / 2)
    layout.put(a, "torso.e2", (V.get(x, "e2") - DEFAULT_E2) / 2)
    for n in LIMB_NAMES:
        for seg in ("x1", "x2"):
            layout.put(a, f"{n}.{seg}", (V.get(x, f"{n}.{seg}") - HANGING) / 2)
        if f"{n}.F" in layout:
            layout.put(a, f"{n}.F", V.get(x, f"{n}.F"))
    return np.clip(a, -1.0, 1.0)
