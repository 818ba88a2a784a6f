"""`solvers.ipopt`: the bound cache of `call`, and JIT with its fallback (speed only: the results are the same)."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

import solvers.ipopt as ipopt
from solvers import PostureProblem, canonical_task


@pytest.fixture(scope="module")
def problem(robot):
    return PostureProblem(robot, canonical_task("single_support"), "II")


def test_call_follows_bounds_changed_in_place(problem):
    stage = problem.stages[0]
    nlp = stage.nlp
    x0, p = problem.random_start(seed=0), problem.parameters()
    first = ipopt.call(nlp, stage.solver, x0, p, {})
    assert first["success"]
    base = nlp.variables["b"]
    old = nlp.ubx.copy()
    try:
        nlp.ubx[base.start + 2] = float(first["x"][base.start + 2]) - 0.05  # the base must come 5 cm lower
        capped = ipopt.call(nlp, stage.solver, x0, p, {})
        assert capped["x"][base.start + 2] <= nlp.ubx[base.start + 2] + 1e-8
    finally:
        nlp.ubx[:] = old
    again = ipopt.call(nlp, stage.solver, x0, p, {})
    assert np.array_equal(again["x"], first["x"])  # the cache follows the restored bounds too


def test_jit_without_a_compiler_is_the_interpreted_instance(problem, monkeypatch):
    monkeypatch.setattr(shutil, "which", lambda name: None)
    monkeypatch.delenv("CC", raising=False)
    assert ipopt.c_compiler() is None
    stage = problem.stages[0]
    solver = ipopt.nlpsol(stage.nlp, stage.options, jit=True)
    x0, p = problem.random_start(seed=1), problem.parameters()
    a = ipopt.call(stage.nlp, solver, x0, p, {})
    b = ipopt.call(stage.nlp, stage.solver, x0, p, {})
    assert a["success"] and np.array_equal(a["x"], b["x"])


def test_jit_with_a_failing_compiler_falls_back(problem, monkeypatch):
    stage = problem.stages[0]
    monkeypatch.setitem(ipopt.JIT_OPTIONS, "jit_options", {"flags": ["--no-such-flag"], "verbose": False})
    monkeypatch.setattr(ipopt, "c_compiler", lambda: "gcc")
    solver = ipopt.nlpsol(stage.nlp, stage.options, jit=True)
    r = ipopt.call(stage.nlp, solver, problem.random_start(seed=2), problem.parameters(), {})
    assert r["success"]


@pytest.mark.skipif(ipopt.c_compiler() is None, reason="no C compiler")
def test_jit_instance_solves_like_the_interpreted_one(problem):
    stage = problem.stages[0]
    jitted = ipopt.build_stage(stage.nlp, stage.options, jit=True)
    x0, p = problem.random_start(seed=3), problem.parameters()
    a = ipopt.call(stage.nlp, jitted.solver, x0, p, {})
    b = ipopt.call(stage.nlp, stage.solver, x0, p, {})
    assert a["success"] and b["success"]
    assert abs(a["objective"] - b["objective"]) < 1e-8 and a["iterations"] == b["iterations"]
