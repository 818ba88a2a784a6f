"""The vector formulation (`VECTOR`): the paper's free unit vectors behind `PostureProblem`."""

from __future__ import annotations

import numpy as np

from solvers.nlp.base import PostureNLP
from solvers.nlp.formulation import Formulation
from solvers.robots.model import RobotModel
from solvers.solution import Solution
from solvers.vector.initial import random_initial_guess, vector_from_solution
from solvers.vector.nlp import build_posture_nlp
from solvers.vector.state import vector_state


def _from_solution(nlp: PostureNLP, robot: RobotModel, sol: Solution, staged: bool) -> np.ndarray:
    return vector_from_solution(nlp, robot, sol)


VECTOR = Formulation(
    name="vector",
    build_nlp=build_posture_nlp,
    random_start=random_initial_guess,
    from_solution=_from_solution,
    state=vector_state,
)
