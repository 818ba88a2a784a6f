"""Start planning (`solvers.starts`) without a solve: which starts a plan lists, in which order and with which
record, and which run its outcome keeps at what cost. The runs an outcome reads are plain records (success,
objective, status, per-stage iterations and times): that bookkeeping is what is under test, and every expected
value is worked out by hand from them. The merits are the stage's own (`solvers.ipopt.merit`), computed here
independently of the plan."""

from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest

from solvers import MolEnvError, PostureProblem, canonical_task, coman
from solvers.assembly import Outcome
from solvers.errors import GuessUnavailableError
from solvers.ipopt import merit
from solvers.starts import (
    InitialGuess,
    Prediction,
    Start,
    StartPlan,
    _cost,
    _source_of,
    _Unavailable,
    candidates_of,
    choose_guess,
    given_start,
    guess_merit,
    guess_record,
    is_guess_like,
    plan_starts,
    predict_many,
    random_start,
    registered_providers,
)

ROBOT = coman()


@pytest.fixture(scope="module")
def problem() -> PostureProblem:
    """Standing, variant III: stage II (72 variables) then the joint-limited stage (96, with the axes)."""
    p = PostureProblem(ROBOT, canonical_task("standing"), variant="III")
    assert [s.nlp.n_variables for s in p.stages] == [72, 96]
    return p


@dataclass
class Run:
    """A run of the stages as `StartPlan.outcome` reads it."""

    success: bool
    objective: float
    status: str
    stages: list[dict[str, Any]] = field(default_factory=list)


def stage(iterations: int, solve_time_s: float, ipopt_time_s: float | None = None) -> dict[str, Any]:
    out: dict[str, Any] = {"iterations": iterations, "solve_time_s": solve_time_s}
    if ipopt_time_s is not None:
        out["ipopt_time_s"] = ipopt_time_s
    return out


def params(problem: PostureProblem) -> np.ndarray:
    return problem.parameters(problem.task, checked=True)


# -- the cost of runs and the outcome -----------------------------------------------------------------------
def test_the_cost_of_runs_sums_every_stage_of_every_run() -> None:
    runs = [
        Run(True, 1.0, "a", [stage(3, 0.25, 0.125), stage(4, 0.5, 0.25)]),
        Run(False, 2.0, "b", [stage(5, 1.0, 0.5)]),
    ]
    cost = _cost(runs)
    assert cost == {"iterations": 12, "solve_time_s": 1.75, "ipopt_time_s": 0.875}
    assert type(cost["iterations"]) is int and type(cost["solve_time_s"]) is float
    # one stage without IPOPT's own time: that sum is unknown, not the sum of the others
    partial = _cost([Run(True, 1.0, "a", [stage(3, 0.25, 0.125), stage(4, 0.5)])])
    assert partial == {"iterations": 7, "solve_time_s": 0.75, "ipopt_time_s": None}
    assert _cost([]) == {"iterations": 0, "solve_time_s": 0.0, "ipopt_time_s": None}


def test_a_plan_without_predicted_starts_keeps_its_one_run() -> None:
    plan = StartPlan([Start(0, np.zeros(3), None, "random")])
    assert plan.outcome([Run(False, 9.0, "x", [stage(1, 0.5)])]) == Outcome(0)
    assert not plan.needs_fallback([Run(False, 9.0, "x")])  # no fallback to run


def test_the_best_successful_attempt_is_kept_and_every_attempt_is_paid_for() -> None:
    """Three attempts (candidates 4, 1, 0 in merit order): the second fails with the lowest objective, so the
    third (objective 3 < 5) is kept; its candidate index is 0."""
    guess = guess_record("net", "all", 0.5, candidates=5, tried=[4, 1, 0])
    plan = StartPlan([Start(0, np.zeros(3), None, "cold")] * 3, Start(0, np.ones(3), None, "random"), guess, [4, 1, 0])
    runs = [
        Run(True, 5.0, "Solve_Succeeded", [stage(10, 1.0, 0.5)]),
        Run(False, 1.0, "Infeasible_Problem_Detected", [stage(20, 2.0, 1.0)]),
        Run(True, 3.0, "Solved_To_Acceptable_Level", [stage(30, 4.0, 2.0)]),
    ]
    assert not plan.needs_fallback(runs)
    out = plan.outcome(runs)
    total = {"iterations": 60, "solve_time_s": 7.0, "ipopt_time_s": 3.5}
    assert out == Outcome(2, guess | {"selected": 0, "total": total}, "Solved_To_Acceptable_Level", None, 60, 7.0)
    assert plan.guess == guess and plan.guess["selected"] is None  # the plan's record is not changed


def test_when_every_attempt_fails_the_fallback_is_kept_with_the_attempts_cost() -> None:
    guess = guess_record("net", "all", 0.5, candidates=2, tried=[1, 0])
    plan = StartPlan([Start(0, np.zeros(3), None, "cold")] * 2, Start(0, np.ones(3), None, "random"), guess, [1, 0])
    attempts = [
        Run(False, 1.0, "Maximum_Iterations_Exceeded", [stage(5, 1.0, 0.5)]),
        Run(False, 0.5, "Infeasible_Problem_Detected", [stage(7, 2.0, 1.0)]),
    ]
    assert plan.needs_fallback(attempts)
    fallback = Run(True, 2.0, "Solve_Succeeded", [stage(11, 4.0, 2.0), stage(2, 0.5, 0.25)])
    out = plan.outcome([*attempts, fallback])
    assert out.kept == 2 and out.start == "random_fallback" and (out.iterations, out.solve_time_s) == (25, 7.5)
    assert out.status == "Solve_Succeeded (random fallback: the net start ended with Maximum_Iterations_Exceeded)"
    attempt = {"iterations": 12, "solve_time_s": 3.0, "ipopt_time_s": 1.5, "status": "Maximum_Iterations_Exceeded"}
    total = {"iterations": 25, "solve_time_s": 7.5, "ipopt_time_s": 3.75}
    assert out.guess == guess | {"selected": 1, "fallback": True, "attempt": attempt, "total": total}
    assert plan.guess == guess
    no_fallback = StartPlan(plan.attempts, None, guess, [1, 0])
    assert not no_fallback.needs_fallback(attempts)


def test_an_unavailable_prediction_keeps_the_default_run_and_says_why() -> None:
    plan = StartPlan([Start(0, np.zeros(3), None, "random")], None, {"source": "learned"}, unavailable="is gone")
    out = plan.outcome([Run(True, 1.0, "Solve_Succeeded", [stage(7, 0.5, 0.25)])])
    total = {"iterations": 7, "solve_time_s": 0.5, "ipopt_time_s": 0.25}
    status = "Solve_Succeeded (random fallback: the learned start is gone)"
    assert out == Outcome(0, {"source": "learned", "total": total}, status, "random_fallback", 7, 0.5)


# -- the plan for given starts --------------------------------------------------------------------------------
def test_the_random_start_is_the_formulations_draw_of_the_seed(problem: PostureProblem) -> None:
    task = problem.task
    plan = plan_starts(problem, task, params(problem), "random", 3)
    expected = problem.formulation.random_start(problem.stages[0].nlp, ROBOT, task, np.random.default_rng(3))
    assert len(plan.attempts) == 1 and plan.fallback is None and plan.guess is None and plan.tried == []
    start = plan.attempts[0]
    assert (start.stage, start.multipliers, start.label) == (0, None, "random")
    np.testing.assert_array_equal(start.x, expected)
    assert not np.array_equal(random_start(problem, task, 4).x, expected)


def test_a_flat_array_starts_the_stage_of_its_size(problem: PostureProblem) -> None:
    p = params(problem)
    for k, n in enumerate((72, 96)):
        x = np.linspace(-0.5, 0.5, n)
        (start,) = plan_starts(problem, problem.task, p, x.reshape(2, -1), 0).attempts
        assert (start.stage, start.multipliers, start.label) == (k, None, "cold")
        np.testing.assert_array_equal(start.x, x)
        lam = {"lam_g": np.zeros(problem.stages[k].nlp.n_constraints), "lam_x": np.zeros(n)}
        (warm,) = plan_starts(problem, problem.task, p, x, 0, lam).attempts
        assert (warm.stage, warm.label) == (k, "warm") and warm.multipliers is not None
        assert {key: v.size for key, v in warm.multipliers.items()} == {key: v.size for key, v in lam.items()}


def test_given_starts_that_cannot_be_used_are_refused_with_what_to_fix(problem: PostureProblem) -> None:
    p, task = params(problem), problem.task
    sizes = r"an initial vector must hold the finite variables of a stage \(72 or 96 numbers\)"
    with pytest.raises(MolEnvError, match=sizes + r", got shape \(5,\)$"):
        plan_starts(problem, task, p, np.zeros(5), 0)
    with pytest.raises(MolEnvError, match=sizes + r", got shape \(72,\)$"):
        plan_starts(problem, task, p, np.full(72, np.nan), 0)
    with pytest.raises(MolEnvError, match=r"^init_multipliers needs a flat-array init, not a random start$"):
        plan_starts(problem, task, p, "random", 0, {"lam_g": [], "lam_x": []})
    with pytest.raises(MolEnvError, match=r"^init must be 'random', a Solution or a flat array, got 'learned'$"):
        given_start(problem, task, "learned", 0, None)
    guess = InitialGuess(np.zeros(72), source="z")
    with pytest.raises(MolEnvError, match=r"^init_multipliers is for a flat-array init; an InitialGuess carries"):
        plan_starts(problem, task, p, guess, 0, {"lam_g": [], "lam_x": []})
    with pytest.raises(MolEnvError, match=r"^select must be 'merit' or 'all', got 'best'$"):
        plan_starts(problem, task, p, guess, 0, select="best")  # type: ignore[arg-type]
    with pytest.raises(MolEnvError, match=r"the 'z' guess has 5$"):
        plan_starts(problem, task, p, InitialGuess(np.zeros(5), source="z"), 0)


# -- the plan for predicted starts ----------------------------------------------------------------------------
def test_merit_selection_solves_the_lowest_merit_and_keeps_the_default_as_fallback(problem: PostureProblem) -> None:
    """Candidates: all-zero unit vectors of the joint-limited stage (a poor merit) and the default start itself
    (the random start of seed 0: the default's merit exactly). A tie goes to the candidate."""
    p, task = params(problem), problem.task
    default_x = random_start(problem, task, 0).x
    m_default = merit(problem.stages[0], default_x, p)
    zeros, same = InitialGuess(np.zeros(96), source="zeros"), InitialGuess(default_x.copy(), source="copy")
    m_zeros = merit(problem.stages[0], np.zeros(72), p)  # read on the first stage by block names
    assert m_zeros > m_default
    plan = plan_starts(problem, task, p, [zeros, same], 0)
    assert [(s.stage, s.label) for s in plan.attempts] == [(0, "cold")] and plan.tried == [1]
    np.testing.assert_array_equal(plan.attempts[0].x, default_x)
    assert plan.fallback is not None and plan.fallback.label == "random"
    np.testing.assert_array_equal(plan.fallback.x, default_x)
    g = plan.guess
    assert g is not None and g["merits"] == pytest.approx([m_zeros, m_default], rel=1e-12)
    assert g["default_merit"] == pytest.approx(m_default, rel=1e-12)
    assert {k: g[k] for k in ("source", "candidates", "selected", "tried", "select", "fallback")} == {
        "source": "copy+zeros", "candidates": 2, "selected": None, "tried": [1], "select": "merit", "fallback": False
    }  # fmt: skip
    assert set(plan.timings) == {"predict_s", "select_s"} and g["predict_time_s"] == pytest.approx(
        plan.timings["predict_s"] + plan.timings["select_s"]
    )
    assert plan.unavailable is None


def test_select_all_tries_every_candidate_in_merit_order(problem: PostureProblem) -> None:
    p, task = params(problem), problem.task
    default_x = random_start(problem, task, 0).x
    guesses = [InitialGuess(np.zeros(96), source="zeros"), InitialGuess(default_x, source="copy")]
    plan = plan_starts(problem, task, p, guesses, 0, select="all")
    assert plan.tried == [1, 0] and [s.stage for s in plan.attempts] == [0, 1]
    assert plan.guess is not None and plan.guess["tried"] == [1, 0] and plan.guess["select"] == "all"
    assert plan.fallback is not None  # with "all", the default start is only the fallback
    only_zeros = plan_starts(problem, task, p, guesses[:1], 0, select="all")
    assert only_zeros.tried == [0] and only_zeros.attempts[0].stage == 1


def test_a_candidate_that_looks_worse_than_the_default_is_not_solved(problem: PostureProblem) -> None:
    p, task = params(problem), problem.task
    default_x = random_start(problem, task, 0).x
    plan = plan_starts(problem, task, p, InitialGuess(np.zeros(96), source="zeros"), 0)
    assert len(plan.attempts) == 1 and plan.fallback is None and plan.tried == []
    assert plan.attempts[0].label == "random"
    np.testing.assert_array_equal(plan.attempts[0].x, default_x)
    g = plan.guess
    assert g is not None and g["selected"] == "default" and g["tried"] == [] and g["candidates"] == 1
    assert g["default_merit"] == pytest.approx(merit(problem.stages[0], default_x, p), rel=1e-12)
    assert set(g) == set(guess_record("zeros", "merit", 0.0)) and set(plan.timings) == {"predict_s", "select_s"}


def test_without_fallback_there_is_no_default_start(problem: PostureProblem) -> None:
    p, task = params(problem), problem.task
    plan = plan_starts(problem, task, p, InitialGuess(np.zeros(96), source="zeros"), 0, fallback=False)
    assert plan.fallback is None and plan.tried == [0] and plan.attempts[0].stage == 1
    assert plan.guess is not None and plan.guess["default_merit"] is None and plan.guess["selected"] is None


def test_without_a_seed_the_default_start_is_drawn_fresh(problem: PostureProblem) -> None:
    p, task = params(problem), problem.task
    guess = InitialGuess(np.zeros(96), source="zeros")
    a, b = (plan_starts(problem, task, p, guess, None, select="all") for _ in range(2))
    assert a.fallback is not None and b.fallback is not None
    assert not np.array_equal(a.fallback.x, b.fallback.x)
    assert a.guess is not None and math.isfinite(a.guess["default_merit"])


def test_a_candidate_start_is_a_flat_float_vector(problem: PostureProblem) -> None:
    p, task = params(problem), problem.task
    ints = np.zeros((8, 12), dtype=int)
    plan = plan_starts(problem, task, p, InitialGuess(ints, source="ints"), 0, fallback=False)
    x = plan.attempts[0].x
    assert x.shape == (96,) and x.dtype == np.float64 and plan.attempts[0].stage == 1


def test_a_solution_starts_its_own_stage_warm_or_is_converted(problem: PostureProblem) -> None:
    """A joint-limited solution of the problem starts the joint-limited stage from a copy of its x, warm with
    its multipliers, cold without both; a solution of another layout (the joint model's) is converted to the first
    stage's variables, cold."""
    import dataclasses

    p, task = params(problem), problem.task
    sol = problem.solve(seed=0)
    (start,) = plan_starts(problem, task, p, sol, 0).attempts
    assert (start.stage, start.label) == (1, "warm")
    np.testing.assert_array_equal(start.x, sol.x)
    assert start.x is not sol.x and start.multipliers is not None
    np.testing.assert_array_equal(start.multipliers["lam_g"], sol.lam_g)
    np.testing.assert_array_equal(start.multipliers["lam_x"], sol.lam_x)
    for lam in ({"lam_g": None}, {"lam_x": None}):
        (cold,) = plan_starts(problem, task, p, dataclasses.replace(sol, **lam), 0).attempts
        assert (cold.stage, cold.label, cold.multipliers) == (1, "cold", None)
        np.testing.assert_array_equal(cold.x, sol.x)
    other = PostureProblem(ROBOT, task, variant="II", model="joint").solve(seed=0)
    assert other.x is not None and other.x.size == 58 and other.lam_g is not None
    (converted,) = plan_starts(problem, task, p, other, 0).attempts
    assert (converted.stage, converted.label, converted.multipliers) == (0, "cold", None)
    nlp = problem.stages[0].nlp
    np.testing.assert_array_equal(converted.x, problem.formulation.from_solution(nlp, ROBOT, other, False))
    with pytest.raises(MolEnvError, match=r"^init_multipliers is for a flat-array init; a Solution carries its own$"):
        plan_starts(problem, task, p, sol, 0, {"lam_g": [], "lam_x": []})


def test_a_flat_array_start_is_float(problem: PostureProblem) -> None:
    (start,) = plan_starts(problem, problem.task, params(problem), np.zeros(72, dtype=int), 0).attempts
    assert start.x.dtype == np.float64 and start.x.shape == (72,)


def test_an_unknown_provider_name_lists_the_known_starts(problem: PostureProblem) -> None:
    names = ["random", *registered_providers()]
    with pytest.raises(
        MolEnvError, match=re.escape(f"init 'nope' is not a known start; use one of {names}, a Solution")
    ):
        plan_starts(problem, problem.task, params(problem), "nope", 0)


def test_a_guess_with_multipliers_is_a_warm_start(problem: PostureProblem) -> None:
    p, task = params(problem), problem.task
    nlp = problem.stages[1].nlp
    warm = InitialGuess(np.zeros(96), np.zeros(nlp.n_constraints), np.zeros(96), source="w")
    plan = plan_starts(problem, task, p, warm, 0, fallback=False)
    assert plan.attempts[0].label == "warm" and plan.attempts[0].stage == 1
    assert plan.attempts[0].multipliers is not None and plan.attempts[0].multipliers["lam_g"].size == nlp.n_constraints
    half = InitialGuess(np.zeros(96), np.zeros(nlp.n_constraints), None, source="w")
    assert half.multipliers is None
    assert plan_starts(problem, task, p, half, 0, fallback=False).attempts[0].label == "cold"
    with pytest.raises(MolEnvError, match=r"init_multipliers\['lam_g'\] must hold"):
        plan_starts(problem, task, p, InitialGuess(np.zeros(96), np.zeros(3), np.zeros(96)), 0)


def test_an_unavailable_provider_leaves_the_default_start(problem: PostureProblem) -> None:
    class Gone:
        source = "gone"

        def guesses(self, problem: Any, task: Any) -> list[InitialGuess]:
            raise GuessUnavailableError("no model for this robot")

    p, task = params(problem), problem.task
    plan = plan_starts(problem, task, p, Gone(), 5)
    assert plan.unavailable == "is unavailable: no model for this robot" and plan.fallback is None
    assert [s.label for s in plan.attempts] == ["random"]
    np.testing.assert_array_equal(plan.attempts[0].x, random_start(problem, task, 5).x)
    g = plan.guess
    assert g is not None and g["source"] == "gone" and g["selected"] == "default" and g["fallback"] is True
    assert g["select"] == "merit" and plan_starts(problem, task, p, Gone(), 5, select="all").guess["select"] == "all"
    assert g["unavailable"] == plan.unavailable and g["candidates"] == 0 and g["tried"] == []
    assert set(plan.timings) == {"predict_s"} and g["predict_time_s"] == plan.timings["predict_s"]
    t0 = time.perf_counter()
    timed = plan_starts(problem, task, p, Gone(), 5).guess
    assert timed is not None and 0 <= timed["predict_time_s"] <= time.perf_counter() - t0
    with pytest.raises(GuessUnavailableError, match="no model for this robot"):
        plan_starts(problem, task, p, Gone(), 5, strict=True)


# -- candidates, merits and the other entry points -------------------------------------------------------------
def test_non_finite_candidates_are_dropped_and_none_left_is_unavailable(problem: PostureProblem) -> None:
    good = InitialGuess(np.zeros(72), source="b")
    nan_x = InitialGuess(np.full(96, np.nan), source="a")
    nan_lam = InitialGuess(np.zeros(72), np.full(problem.stages[0].nlp.n_constraints, np.inf), np.zeros(72), "c")
    out, source, _ = candidates_of([nan_x, good, nan_lam], problem, problem.task)
    assert out == [good] and source == "a+b+c"
    with pytest.raises(GuessUnavailableError, match=r"^its prediction was not finite \(2 candidate\(s\) of NaN"):
        candidates_of([nan_x, nan_lam], problem, problem.task)
    with pytest.raises(MolEnvError, match=r"^a guess provider must return one or more InitialGuess objects$"):
        candidates_of([good, "x"], problem, problem.task)  # type: ignore[list-item]
    with pytest.raises(MolEnvError, match=r"the 'a' guess has 5$"):
        candidates_of(InitialGuess(np.zeros(5), source="a"), problem, problem.task)
    pred = Prediction([good], "net", predict_time_s=0.25)
    assert candidates_of(pred, problem, problem.task) == ([good], "b", 0.25)


def test_a_guess_merit_is_read_on_the_first_stage(problem: PostureProblem) -> None:
    """A joint-limited vector is scored on stage II's blocks (its axes dropped), like the default start; a
    vector of no stage's size, or not finite, scores +inf."""
    p = params(problem)
    x96 = np.linspace(-0.9, 0.9, 96)
    v0, v1 = problem.stages[0].nlp.variables, problem.stages[1].nlp.variables
    x72 = np.concatenate([x96[v1[n]] for n in v0.blocks])
    assert set(v1.blocks) - set(v0.blocks)  # the joint-limited stage has blocks of its own (the axes)
    expected = merit(problem.stages[0], x72, p)
    assert guess_merit(problem, p, InitialGuess(x96)) == pytest.approx(expected, rel=1e-12)
    assert guess_merit(problem, p, InitialGuess(x72)) == pytest.approx(expected, rel=1e-12)
    assert guess_merit(problem, p, InitialGuess(np.zeros(5))) == math.inf
    assert guess_merit(problem, p, InitialGuess(np.full(96, np.nan))) == math.inf
    assert guess_merit(problem, p, InitialGuess(x96.reshape(8, 12))) == pytest.approx(expected, rel=1e-12)  # flat


def test_a_vector_with_no_reading_on_the_first_stage_is_scored_on_its_own() -> None:
    """Stages listed joint-limited first: stage II's vector lacks the first stage's axis blocks, so it cannot be
    read there and scores on its own stage."""
    from types import SimpleNamespace

    real = PostureProblem(ROBOT, canonical_task("standing"), variant="III")
    swapped = SimpleNamespace(robot=real.robot, formulation=real.formulation, stages=real.stages[::-1])
    p = params(real)
    x72 = np.linspace(-0.9, 0.9, 72)
    expected = merit(real.stages[0], x72, p)
    assert guess_merit(swapped, p, InitialGuess(x72)) == pytest.approx(expected, rel=1e-12)
    x96 = np.linspace(-0.9, 0.9, 96)
    assert guess_merit(swapped, p, InitialGuess(x96)) == pytest.approx(merit(real.stages[1], x96, p), rel=1e-12)


def test_choose_guess_picks_what_merit_selection_would_solve(problem: PostureProblem) -> None:
    task = problem.task
    p = params(problem)
    default_x = random_start(problem, task, 0).x
    zeros, same = InitialGuess(np.zeros(96), source="zeros"), InitialGuess(default_x.copy(), source="copy")
    chosen, info = choose_guess(problem, task, [zeros, same], seed=0)
    assert chosen is same and info["selected"] == 1 and info["source"] == "copy+zeros" and info["candidates"] == 2
    assert info["predict_time_s"] >= 0
    chosen, info = choose_guess(problem, task, [zeros], seed=0)  # the default start looks better
    assert chosen is None and info["selected"] == "default"
    chosen, info = choose_guess(problem, task, [zeros])  # no seed: no default start in the set
    assert chosen is zeros and info["selected"] == 0
    assert guess_merit(problem, p, zeros) > merit(problem.stages[0], default_x, p)

    class Gone:
        def guesses(self, problem: Any, task: Any) -> list[InitialGuess]:
            raise GuessUnavailableError("not trained")

    t0 = time.perf_counter()
    chosen, info = choose_guess(problem, task, Gone(), seed=0)
    assert chosen is None and info["selected"] == "default" and info["unavailable"] == "is unavailable: not trained"
    assert info["source"] == "Gone" and info["candidates"] == 0
    assert 0 <= info["predict_time_s"] <= time.perf_counter() - t0
    t0 = time.perf_counter()
    _, info = choose_guess(problem, task, [zeros])
    assert 0 <= info["predict_time_s"] <= time.perf_counter() - t0
    for seed in range(8):  # a candidate equal to the default start of the seed wins the tie
        x = random_start(problem, task, seed).x
        chosen, info = choose_guess(problem, task, [InitialGuess(x.copy(), source="copy")], seed=seed)
        assert chosen is not None and info["selected"] == 0, seed


def test_choose_guess_scores_the_task_it_is_given(problem: PostureProblem) -> None:
    """Of the optima of standing and of a standing with a foot 2 cm further, each is chosen for its own task
    (the other's targets make it infeasible there), and a provider is asked about that task."""
    from tests.solvers.test_warm import neighbour

    other = neighbour(problem.task, 0.02)
    opt_here, opt_there = problem.solve(seed=0), problem.solve(task=other, seed=0)
    assert opt_here.success and opt_there.success
    pair = [InitialGuess(opt_here.x, source="here"), InitialGuess(opt_there.x, source="there")]
    assert choose_guess(problem, problem.task, pair)[1]["selected"] == 0
    assert choose_guess(problem, other, pair)[1]["selected"] == 1
    asked: list[Any] = []

    class Recorder:
        def guesses(self, problem: Any, task: Any) -> list[InitialGuess]:
            asked.append(task)
            return pair

    assert choose_guess(problem, other, Recorder())[1]["selected"] == 1
    assert [t.limbs for t in asked] == [other.limbs]


def test_predict_many_asks_a_batched_provider_once(problem: PostureProblem) -> None:
    tasks = [problem.task, problem.task]
    guess = InitialGuess(np.zeros(72), source="b")

    class Batched:
        calls = 0

        def guesses(self, problem: Any, task: Any) -> list[InitialGuess]:
            return [guess]

        def predictions(self, problem: Any, tasks: list[Any]) -> list[Prediction]:
            Batched.calls += 1
            return [Prediction([guess], "b", 0.5) for _ in tasks]

    out = predict_many(problem, tasks, Batched())
    assert Batched.calls == 1 and out == [Prediction([guess], "b", 0.5)] * 2
    assert predict_many(problem, [], Batched()) == [] and Batched.calls == 1
    plain = [guess]
    assert predict_many(problem, tasks, plain) == [plain, plain]
    assert predict_many(problem, tasks, "random") == ["random", "random"]

    class Short(Batched):
        def predictions(self, problem: Any, tasks: list[Any]) -> list[Prediction]:
            return [Prediction([guess], "b")]

    with pytest.raises(
        MolEnvError, match=r"^a provider's predictions\(problem, tasks\) must return one Prediction per task$"
    ):
        predict_many(problem, tasks, Short())

    class Gone(Batched):
        def predictions(self, problem: Any, tasks: list[Any]) -> list[Prediction]:
            raise GuessUnavailableError("not trained")

    gone = Gone()
    assert predict_many(problem, tasks, gone) == [gone, gone]
    with pytest.raises(GuessUnavailableError, match="not trained"):
        predict_many(problem, tasks, gone, strict=True)


def test_what_counts_as_a_predicted_start() -> None:
    guess = InitialGuess(np.zeros(3))
    assert is_guess_like("learned") and not is_guess_like("random")
    assert is_guess_like(guess) and is_guess_like([guess, guess]) and is_guess_like((guess,))
    assert is_guess_like(Prediction([guess], "b"))
    assert not is_guess_like([]) and not is_guess_like([guess, np.zeros(3)]) and not is_guess_like(np.zeros(3))
    assert _source_of("knn") == "knn" and _source_of(Prediction([guess], "net")) == "net"
    assert _source_of([guess]) == "list"  # no source of its own: the type's name
    assert guess.source == "guess" and guess.multipliers is None
    lam = InitialGuess(np.zeros(2), [1, 2], [3, 4]).multipliers
    assert lam is not None and lam["lam_g"].dtype == float and lam["lam_x"].tolist() == [3.0, 4.0]
    assert lam["lam_g"].tolist() == [1.0, 2.0]


def test_the_package_registers_its_providers_and_an_unavailable_one_refuses() -> None:
    assert {"learned", "knn", "rl"} <= set(registered_providers())
    with pytest.raises(GuessUnavailableError, match=r"^not for this robot$"):
        _Unavailable("not for this robot").guesses(None, None)


def test_the_guess_record_lists_every_field() -> None:
    assert guess_record("net", "merit", 0.5) == {
        "source": "net", "candidates": 0, "selected": None, "tried": [], "merits": [], "default_merit": None,
        "select": "merit", "predict_time_s": 0.5, "fallback": False,
    }  # fmt: skip
    full = guess_record("net", "all", 1.5, candidates=2, selected="default", tried=[1], merits=[2.0], default_merit=1.0,
                        fallback=True)  # fmt: skip
    assert full == {
        "source": "net", "candidates": 2, "selected": "default", "tried": [1], "merits": [2.0],
        "default_merit": 1.0, "select": "all", "predict_time_s": 1.5, "fallback": True,
    }  # fmt: skip
