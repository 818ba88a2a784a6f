"""The vector formulation (`VECTOR`): the paper's free unit vectors behind `PostureProblem`."""

from __future__ import annotations

from solvers.nlp.formulation import Formulation
from solvers.vector.initial import random_initial_guess, vector_from_solution
from solvers.vector.nlp import build_posture_nlp
from solvers.vector.state import vector_state
from solvers.vector.swivel import turn_into_range

VECTOR = Formulation(
    "vector",
    build_posture_nlp,
    random_initial_guess,
    vector_from_solution,
    vector_state,
    turn_into_range=turn_into_range,
)
