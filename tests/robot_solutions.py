"""Canonical solutions of URDF robots, solved once per test session and shared by the modules that hold, place
or check them (treat them as read-only)."""

from __future__ import annotations

import functools

from solvers import PostureProblem, canonical_task
from solvers.robots import load_urdf_robot
from solvers.solution import Solution


@functools.lru_cache(maxsize=8)
def canonical_solution(robot: str, task: str) -> Solution:
    """`task` solved on the catalog robot `robot` (its default model), variant III, seed 0."""
    model = load_urdf_robot(robot).model
    return PostureProblem(model, canonical_task(task, model), variant="III").solve(seed=0)
