"""The `model` field of a solution: written by every formulation, "vector" for files written before it."""

from __future__ import annotations

import json

import pytest

from solvers import InvalidSolutionError, Solution


def test_solution_model_field(solutions):
    data = json.loads(solutions[("standing", "II")].to_json())
    assert data["model"] == "vector"
    del data["model"]
    assert Solution.from_dict(data).model == "vector"  # files written before the field
    data["model"] = "molecule"
    with pytest.raises(InvalidSolutionError, match="'model' must be one of"):
        Solution.from_dict(data)
