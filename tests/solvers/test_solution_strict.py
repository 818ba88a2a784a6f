"""`Solution.from_dict` refuses what no solver writes (issue 14): an unknown variant, weights that are not numbers,
a torso frame that is not orthonormal."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from solvers import PostureProblem, Solution, canonical_task, coman
from solvers.errors import InvalidSolutionError


@pytest.fixture(scope="module")
def solution_dict() -> dict:
    sol = PostureProblem(coman(), canonical_task("standing"), variant="II").solve(seed=0)
    return sol.to_dict()


def _frame(d: dict) -> None:
    d["torso_frame"] = (np.array(d["torso_frame"]) * 1.1).tolist()


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.__setitem__("variant", "IV"), r"'variant' must be one of \['I', 'II', 'III'\]"),
        (lambda d: d["weights"].__setitem__("torque", "abc"), "weights.torque"),
        (lambda d: d["weights"].__setitem__("alpha", ["x", 0, 1]), r"weights.alpha\[0\]"),
        (_frame, "torso_frame must be orthonormal"),
    ],
)
def test_from_dict_refuses_what_no_solver_writes(solution_dict, change, message):
    assert Solution.from_dict(solution_dict).success  # the original loads
    d = copy.deepcopy(solution_dict)
    change(d)
    with pytest.raises(InvalidSolutionError, match=message):
        Solution.from_dict(d)
