"""A tiny solved training set (a few tasks per family, one random start each), shared by the training tests."""

from __future__ import annotations

import numpy as np
import pytest

from mol_env.encoding import encode_task
from solvers import coman
from solvers.ipopt import nlp_layout
from solvers.problem import PostureProblem
from solvers.tasks.sampling import TaskSampler, family_names
from training.train import FamilyArrays

TASKS_PER_FAMILY = 4
SMALL_FAMILIES = ("standing", "quadruped_sym")


@pytest.fixture(scope="session")
def problems() -> dict[str, PostureProblem]:
    return {f: PostureProblem(coman(), TaskSampler(f).nominal, "III") for f in family_names()}


def solved_arrays(problems, families, n: int, seed: int) -> dict[str, FamilyArrays]:
    out = {}
    for fi, f in enumerate(families):
        rows = []
        for i in range(n):
            task = TaskSampler(f).sample(np.random.default_rng([seed, fi, i]))
            sol = problems[f].solve(task=task, seed=i)
            if sol.success:
                rows.append((encode_task(task), sol.x, sol.lam_g, sol.lam_x))
        enc, x, lg, lx = (np.array(v) for v in zip(*rows, strict=True))
        out[f] = FamilyArrays(enc, x, lg, lx, nlp_layout(problems[f].stages[-1].nlp))
    return out


@pytest.fixture(scope="session")
def arrays(problems) -> dict[str, FamilyArrays]:
    """TASKS_PER_FAMILY solved tasks of each of SMALL_FAMILIES."""
    return solved_arrays(problems, SMALL_FAMILIES, TASKS_PER_FAMILY, seed=0)
