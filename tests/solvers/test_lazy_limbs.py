"""A solve's limbs are worked out on first use (`solvers.solution.LazyLimbs`): the same numbers as the eager
assembly, built once, and a copy, pickle or file of the solution holds them as a plain dict."""

from __future__ import annotations

import copy
import json
import pickle

import numpy as np
import pytest

from solvers import PostureProblem, Solution
from solvers.assembly import assemble_limbs
from solvers.solution import LazyLimbs
from solvers.tasks.canonical import canonical_task


@pytest.fixture(scope="module")
def solved(robot):
    problem = PostureProblem(robot, canonical_task("pick_object"), variant="III")
    return problem, problem.solve(seed=0)


def _limbs_equal(a, b) -> None:
    assert set(a) == set(b)
    for n in a:
        da, db = a[n].to_dict(), b[n].to_dict()
        assert json.dumps(da, sort_keys=True, default=list) == json.dumps(db, sort_keys=True, default=list), n


def test_the_limbs_are_worked_out_once_on_first_use_as_the_eager_assembly_does(robot, solved):
    problem, _ = solved
    fresh = problem.solve(seed=0)
    assert isinstance(fresh.limbs, LazyLimbs) and not fresh.limbs.assembled
    first = fresh.limbs["rarm"]
    assert fresh.limbs.assembled and fresh.limbs["rarm"] is first  # built once, not per read
    nlp = problem.stages[-1].nlp
    state = problem.formulation.state(nlp, robot, problem.task, fresh.x)
    eager = assemble_limbs(robot, problem.task, state, problem.friction, fresh.nlp_layout)
    _limbs_equal(fresh.limbs, eager)
    angles = fresh.limbs["rleg"].joint_angles
    assert angles is not None and angles == eager["rleg"].joint_angles
    assert len(fresh.limbs) == 4 and "lleg" in fresh.limbs and dict(fresh.limbs.items()).keys() == eager.keys()
    force, moment = fresh.net_wrench()  # the statics read through the lazy limbs
    assert np.abs(force).max() < 1e-3 and np.abs(moment).max() < 1e-3


def test_a_copy_a_pickle_and_a_file_of_a_solution_hold_plain_limbs(solved):
    _, sol = solved
    for other in (pickle.loads(pickle.dumps(sol)), copy.deepcopy(sol), copy.copy(sol)):
        assert type(other.limbs) is dict or other.limbs is sol.limbs  # a shallow copy shares the mapping
        _limbs_equal(other.limbs, sol.limbs)
    merged = sol.limbs | {"rleg": sol.limbs["lleg"]}
    assert type(merged) is dict and merged["rleg"] is sol.limbs["lleg"] and merged["rarm"] is sol.limbs["rarm"]
    assert ({"rleg": None} | sol.limbs)["rleg"] is sol.limbs["rleg"] and type(sol.limbs.copy()) is dict
    loaded = Solution.from_json(sol.to_json())
    assert type(loaded.limbs) is dict
    _limbs_equal(loaded.limbs, sol.limbs)
