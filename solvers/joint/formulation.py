"""The joint-space formulation (`JOINT`): the paper's baseline behind `PostureProblem`.

Stage II → stage I of variant III: stage I starts from stage II's posture with the knee/elbow axes reconstructed
as for the vector model (`solvers.robots.kinematics.middle_axis`), its angles put into the ranges
(`solvers.joint.initial.into_bounds`), the forces and torques of stage II, and IPOPT's default barrier start.
Both stages have the same variables and constraints (only the bounds of q differ), so a flat-array init starts
at the first stage; a `Solution` init of variant I/III starts variant III at stage I.
"""

from __future__ import annotations

import numpy as np

from solvers.joint.initial import joint_vector_from_solution, random_joint_guess
from solvers.joint.nlp import build_joint_nlp
from solvers.joint.state import joint_state
from solvers.nlp.base import PostureNLP
from solvers.nlp.formulation import Formulation, from_joint_limits
from solvers.robots.model import RobotModel
from solvers.solution import Solution


def _from_solution(nlp: PostureNLP, robot: RobotModel, sol: Solution, staged: bool) -> np.ndarray:
    return joint_vector_from_solution(nlp, robot, sol, keep_axes=not staged and from_joint_limits(sol))


JOINT = Formulation(
    name="joint",
    build_nlp=build_joint_nlp,
    random_start=random_joint_guess,
    from_solution=_from_solution,
    state=joint_state,
    stages_share_layout=True,
)
