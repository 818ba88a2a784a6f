"""A joint-space solver vector → the SI posture, forces and torques (`solvers.assembly.StaticState`)."""

from __future__ import annotations

import numpy as np

from solvers.assembly import LimbStatics, StaticState
from solvers.joint.coordinates import N_BASE, N_LIMB, limb_vectors, torso_rotation
from solvers.nlp.base import PostureNLP
from solvers.robots.model import LIMB_NAMES, RobotModel
from solvers.tasks.task import Task


def joint_state(nlp: PostureNLP, robot: RobotModel, task: Task, x: np.ndarray) -> StaticState:
    """The statics of the normalised vector `x` of a joint-space `nlp`: base [m], torso frame (rows), per limb
    the segment vectors and middle-joint axis by forward kinematics, contact force [N] and torque [N·m]
    (world frame), and joint torques [N·m] when they are variables."""
    H, W = robot.height, robot.weight
    V = nlp.variables
    q = V.get(x, "q")
    R = torso_rotation(q[3:N_BASE], np)
    limbs: dict[str, LimbStatics] = {}
    for k, n in enumerate(LIMB_NAMES):
        lt = task.limbs[n]
        angles = q[N_BASE + N_LIMB * k : N_BASE + N_LIMB * (k + 1)]
        x1, x2, y1 = limb_vectors(R, angles, np, robot.limbs[n].root)
        limbs[n] = LimbStatics(
            x1=x1,
            x2=x2,
            force=V.get(x, f"{n}.F") * W if f"{n}.F" in V else np.zeros(3),
            contact_torque=(lt.frame.T @ V.get(x, f"{n}.T")) * W * H if f"{n}.T" in V else np.zeros(3),
            joint_torques=(np.stack([V.get(x, f"{n}.t1"), V.get(x, f"{n}.t2")]) * W * H if f"{n}.t1" in V else None),
            middle_axis=y1,
        )
    return StaticState(base=q[0:3] * H, torso_frame=R.T.copy(), limbs=limbs)
