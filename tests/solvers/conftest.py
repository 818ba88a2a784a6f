from __future__ import annotations

import pytest

from solvers import PostureProblem, Solution, canonical_task, canonical_task_names, coman


@pytest.fixture(scope="session")
def robot():
    return coman()


@pytest.fixture(scope="session")
def solutions(robot) -> dict[tuple[str, str], Solution]:
    """Every canonical task solved once from a random start with variants II and III."""
    out = {}
    for name in canonical_task_names():
        for variant in ("II", "III"):
            out[(name, variant)] = PostureProblem(robot, canonical_task(name), variant=variant).solve(seed=0)
    return out
