"""Variant-III solutions of the six canonical tasks by both models at a few seeds, solved once per session and
shared by tests/solvers/test_joint.py and tests/eval/test_verify_joint.py."""

from __future__ import annotations

from functools import cache

from solvers import PostureProblem, Solution, canonical_task, coman
from solvers.joint.problem import JointPostureProblem

SEEDS = (0, 1, 2)


@cache
def iii_solutions(model: str, name: str) -> tuple[Solution, ...]:
    """Variant III of canonical task `name` by `model` ("vector" or "joint") from random starts `SEEDS`."""
    cls = JointPostureProblem if model == "joint" else PostureProblem
    problem = cls(coman(), canonical_task(name), variant="III")
    return tuple(problem.solve(seed=s) for s in SEEDS)


def best(model: str, name: str) -> Solution:
    """The successful solution of lowest objective among `iii_solutions(model, name)`."""
    solved = [s for s in iii_solutions(model, name) if s.success]
    assert solved, f"{model} {name}: no seed of {SEEDS} solved"
    return min(solved, key=lambda s: s.objective)
