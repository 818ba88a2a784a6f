"""`solvers.ipopt`: `call` through the solver's buffer (the keyword call's numbers, bounds read on every call, one
buffer per thread), and JIT with its fallback (speed only: the results are the same)."""

from __future__ import annotations

import shutil
import threading

import numpy as np
import pytest

import solvers.ipopt as ipopt
from solvers import PostureProblem, canonical_task
from solvers.nlp.layout import BlockLayout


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
    assert np.array_equal(again["x"], first["x"])  # the buffer follows the restored bounds too


def _keyword_call(nlp, solver, x0, p, duals):
    r = solver(x0=x0, p=p, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg, **duals)
    return {k: np.asarray(r[k], dtype=float).ravel() for k in ("x", "f", "g", "lam_g", "lam_x")}, solver.stats()


def test_buffered_call_gives_the_keyword_calls_numbers(problem):
    """Cold, then warm with multipliers, then cold again (the warm duals must not leak into the next call)."""
    stage = problem.stages[0]
    nlp, warm = stage.nlp, ipopt.warm_solver(stage)
    x0, p = problem.random_start(seed=3), problem.parameters()
    cold = ipopt.call(nlp, stage.solver, x0, p, {})
    ref, stats = _keyword_call(nlp, stage.solver, x0, p, {})
    assert cold["iterations"] == stats["iter_count"] and cold["status"] == stats["return_status"]
    for key in ("x", "lam_g", "lam_x"):
        assert np.array_equal(cold[key], ref[key])
    assert cold["objective"] == float(ref["f"][0])
    duals = {"lam_g0": cold["lam_g"], "lam_x0": cold["lam_x"]}
    moved = cold["x"] + 1e-3
    w = ipopt.call(nlp, warm, moved, p, duals)
    wref, wstats = _keyword_call(nlp, warm, moved, p, duals)
    assert w["iterations"] == wstats["iter_count"] and np.array_equal(w["x"], wref["x"])
    assert np.array_equal(ipopt.call(nlp, stage.solver, x0, p, {})["x"], cold["x"])
    assert ipopt.call(nlp, stage.solver, x0, p, {})["ipopt_time_s"] > 0


def test_outputs_are_copies_not_the_buffer(problem):
    stage = problem.stages[0]
    p = problem.parameters()
    a = ipopt.call(stage.nlp, stage.solver, problem.random_start(seed=4), p, {})
    kept = a["x"].copy()
    ipopt.call(stage.nlp, stage.solver, problem.random_start(seed=5), p, {})
    assert np.array_equal(a["x"], kept)


def test_each_thread_has_its_own_buffer(problem):
    stage = problem.stages[0]
    x0, p = problem.random_start(seed=6), problem.parameters()
    ipopt.call(stage.nlp, stage.solver, x0, p, {})
    results = []
    t = threading.Thread(target=lambda: results.append(ipopt.call(stage.nlp, stage.solver, x0, p, {})))
    t.start()
    t.join()
    assert len(stage.solver._mol_buffers) == 2
    assert np.array_equal(results[0]["x"], ipopt.call(stage.nlp, stage.solver, x0, p, {})["x"])


def test_block_maxima_per_block_and_for_any_layout():
    viol = np.array([0.0, 2.0, 1.0, 5.0, 3.0, 0.5])

    def layout(blocks: dict[str, slice]) -> BlockLayout:
        return BlockLayout(dict(blocks), size=6)

    tiled = layout({"a": slice(0, 2), "b": slice(2, 3), "c": slice(3, 6)})
    assert ipopt._block_maxima(viol, tiled) == {"a": 2.0, "b": 1.0, "c": 5.0}
    assert ipopt._block_maxima(viol[::-1].copy(), tiled) == {"a": 3.0, "b": 5.0, "c": 2.0}  # the table is kept
    assert ipopt._block_maxima(viol, layout({"c": slice(3, 6), "a": slice(0, 2)})) == {"c": 5.0, "a": 2.0}
    gap = np.array([0.0, 9.0, 1.0, 5.0, 3.0, 0.5])  # the largest entry in no block
    assert ipopt._block_maxima(gap, layout({"a": slice(0, 1), "c": slice(2, 6)})) == {"a": 0.0, "c": 5.0}
    not_to_the_end = layout({"a": slice(0, 2), "b": slice(2, 4)})
    assert ipopt._block_maxima(viol, not_to_the_end) == {"a": 2.0, "b": 5.0}
    grown = BlockLayout()
    grown.add("a", 2)
    assert ipopt._block_maxima(viol[:2], grown) == {"a": 2.0}
    grown.add("b", 4)  # a layout that grows gets its table again
    assert ipopt._block_maxima(viol, grown) == {"a": 2.0, "b": 5.0}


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


def test_merit_is_f_plus_penalty_times_every_violation(problem):
    """The compiled merit against its definition from `violations` (numpy), at a point that violates
    constraints and a bound (the base 100 body lengths up, beyond its ±50 box)."""
    stage = problem.stages[0]
    x, p = problem.random_start(seed=7), problem.parameters()
    x[stage.nlp.variables["b"].start + 2] = 100.0
    f, viol = ipopt.violations(stage, x, p)
    n_g = stage.nlp.n_constraints
    assert viol[:n_g].sum() > 0 and viol[n_g:].sum() > 0
    for penalty in (ipopt.MERIT_PENALTY, 3.0):
        assert ipopt.merit(stage, x, p, penalty) == pytest.approx(f + penalty * viol.sum(), rel=1e-13)
    assert np.isnan(ipopt.merit(stage, np.full_like(x, np.nan), p))


def test_merit_is_nan_where_a_constraint_is_nan_at_a_finite_point():
    """CasADi's fmax drops NaN: a row of g that is NaN at a finite x must not score as satisfied."""
    from types import SimpleNamespace

    import casadi as ca

    from solvers.nlp.layout import BlockLayout

    w, p = ca.SX.sym("w", 2), ca.SX.sym("p", 0)
    variables, constraints = BlockLayout(), BlockLayout()
    variables.add("w", 2)
    constraints.add("root", 1)
    nlp = SimpleNamespace(
        w=w, p=p, f=w[0] ** 2, g=ca.sqrt(w[1]), lbx=np.full(2, -10.0), ubx=np.full(2, 10.0),
        lbg=np.zeros(1), ubg=np.full(1, np.inf), variables=variables, constraints=constraints,
    )  # fmt: skip
    stage = ipopt.IpoptStage(nlp, {}, None)
    assert ipopt.merit(stage, np.array([1.0, 4.0]), np.zeros(0)) == pytest.approx(1.0)
    assert np.isnan(ipopt.merit(stage, np.array([1.0, -4.0]), np.zeros(0)))


def test_a_cold_call_after_a_warm_one_on_the_same_solver_starts_from_zero_duals(problem):
    stage = problem.stages[0]
    nlp, warm = stage.nlp, ipopt.warm_solver(stage)
    x0, p = problem.random_start(seed=8), problem.parameters()
    first = ipopt.call(nlp, warm, x0, p, {"lam_g0": np.ones(nlp.n_constraints), "lam_x0": np.ones(nlp.n_variables)})
    buffer = ipopt._call_buffer(warm)
    assert np.all(buffer.args["lam_g0"] == 1.0)
    again = ipopt.call(nlp, warm, x0, p, {})
    assert not np.any(buffer.args["lam_g0"]) and not np.any(buffer.args["lam_x0"])
    ref, stats = _keyword_call(nlp, warm, x0, p, {})
    assert again["iterations"] == stats["iter_count"] and np.array_equal(again["x"], ref["x"])
    assert first["status"]


def test_no_instance_computes_the_parameters_multipliers(problem):
    """`lam_p` is read nowhere, so CasADi is told not to compute it (`NLPSOL_OPTIONS`: no evaluation of the
    Lagrangian's gradient after each solve), on the cold instance and the warm one alike: it comes out NaN; an
    instance with it gives numbers and the same solution."""
    stage = problem.stages[0]
    nlp = stage.nlp
    x0, p = problem.random_start(seed=0), problem.parameters()

    def lam_p(solver):  # `call` runs the solver through its buffer, which holds the outputs
        return ipopt._call_buffer(solver).res["lam_p"]

    cold = ipopt.call(nlp, stage.solver, x0, p, {})
    assert cold["success"] and lam_p(stage.solver).size == p.size and np.all(np.isnan(lam_p(stage.solver)))
    warm = ipopt.warm_solver(stage)
    ipopt.call(nlp, warm, cold["x"], p, {"lam_g0": cold["lam_g"], "lam_x0": cold["lam_x"]})
    assert np.all(np.isnan(lam_p(warm)))
    with_lam_p = ipopt.ca.nlpsol(
        "posture", "ipopt", {"x": nlp.w, "p": nlp.p, "f": nlp.f, "g": nlp.g},
        {**ipopt.NLPSOL_OPTIONS, "calc_lam_p": True, "ipopt": stage.options},
    )  # fmt: skip
    again = ipopt.call(nlp, with_lam_p, x0, p, {})
    assert np.all(np.isfinite(lam_p(with_lam_p))) and np.array_equal(again["x"], cold["x"])
