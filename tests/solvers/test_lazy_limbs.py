"""A solve's limbs are worked out on first use (`solvers.solution.LazyLimbs`): the same numbers as the eager
assembly, built once, and a copy, pickle or file of the solution holds them as a plain dict."""

from __future__ import annotations

import copy
import json
import pickle
import threading
import time

import numpy as np
import pytest

from solvers import PostureProblem, Solution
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


def test_the_limbs_are_worked_out_once_on_first_use(robot, solved):
    problem, _ = solved
    fresh, eager = problem.solve(seed=0), problem.solve(seed=0)  # the same solve twice; one read at once
    assert len(eager.limbs) == 4  # read at once
    assert isinstance(fresh.limbs, LazyLimbs) and not fresh.limbs.assembled
    problem.solve(task=problem.task, seed=3)  # the problem solves again before the first read
    first = fresh.limbs["rarm"]
    assert fresh.limbs.assembled and fresh.limbs["rarm"] is first  # built once, not per read
    _limbs_equal(fresh.limbs, eager.limbs)
    angles = fresh.limbs["rleg"].joint_angles
    assert angles is not None and angles == eager.limbs["rleg"].joint_angles
    assert len(fresh.limbs) == 4 and "lleg" in fresh.limbs and dict(fresh.limbs.items()).keys() == eager.limbs.keys()
    force, moment = fresh.net_wrench()  # the statics read through the lazy limbs
    assert np.abs(force).max() < 1e-3 and np.abs(moment).max() < 1e-3


def test_a_vector_reused_after_the_call_leaves_the_limbs_as_they_were(solved):
    """The limbs are worked out later from a copy of the vector, not from the caller's array: drawing iterates
    into one buffer gives each `Solution` its own posture."""
    problem, _ = solved
    x0, x1 = problem.random_start(seed=0), problem.random_start(seed=1)
    buffer = x0.copy()
    frame = problem.posture_solution(buffer)
    buffer[:] = x1  # the next iterate, before the first read
    _limbs_equal(frame.limbs, problem.posture_solution(x0.copy()).limbs)
    assert not np.array_equal(frame.limbs["rleg"].joints, problem.posture_solution(x1).limbs["rleg"].joints)


def test_two_threads_reading_at_once_get_one_build():
    builds = []
    barrier = threading.Barrier(2)

    def build():
        builds.append(1)
        time.sleep(0.01)  # a slow build: both threads are inside the first read together
        return {"rleg": object()}

    for _ in range(3):
        limbs, seen = LazyLimbs(build), []
        builds.clear()

        def read(limbs=limbs, seen=seen):
            barrier.wait()
            seen.append(limbs["rleg"])

        threads = [threading.Thread(target=read) for _ in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert len(builds) == 1 and seen[0] is seen[1]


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
