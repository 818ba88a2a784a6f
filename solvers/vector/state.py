"""A vector-model solver vector → the SI posture, forces and torques (`solvers.assembly.StaticState`)."""

from __future__ import annotations

import numpy as np

from solvers.assembly import LimbStatics, StaticState
from solvers.nlp.base import PostureNLP
from solvers.robots.model import LIMB_NAMES, RobotModel
from solvers.tasks.task import Task


def vector_state(nlp: PostureNLP, robot: RobotModel, task: Task, x: np.ndarray) -> StaticState:
    """The statics held by the normalised vector `x` of `nlp`: base [m], torso frame, per limb the segment
    vectors, contact force [N] and torque [N·m] (world frame), joint torques [N·m] when they are variables
    and the middle-joint axis when the NLP has joint limits."""
    H, W = robot.height, robot.weight
    V = nlp.variables
    limbs: dict[str, LimbStatics] = {}
    for n in LIMB_NAMES:
        lt = task.limbs[n]
        limbs[n] = LimbStatics(
            x1=V.get(x, f"{n}.x1"),
            x2=V.get(x, f"{n}.x2"),
            force=V.get(x, f"{n}.F") * W if f"{n}.F" in V else np.zeros(3),
            contact_torque=(lt.frame.T @ V.get(x, f"{n}.T")) * W * H if f"{n}.T" in V else np.zeros(3),
            joint_torques=(np.stack([V.get(x, f"{n}.t1"), V.get(x, f"{n}.t2")]) * W * H if f"{n}.t1" in V else None),
            middle_axis=V.get(x, f"{n}.y1") if f"{n}.y1" in V else None,
        )
    return StaticState(
        base=V.get(x, "b") * H, torso_frame=np.stack([V.get(x, f"e{i}") for i in (1, 2, 3)]), limbs=limbs
    )
