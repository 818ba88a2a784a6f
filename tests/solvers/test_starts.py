"""Predicted starts (`solvers.starts`): selection by merit, solving every candidate, the random fallback, and
the batch runner's guess jobs."""

from __future__ import annotations

import numpy as np
import pytest

from solvers import MolEnvError, PostureProblem, Solution, canonical_task
from solvers.batch import SolveJob, check_jobs, solve_job
from solvers.errors import InvalidJobError
from solvers.starts import GuessProvider, InitialGuess, named_provider
from tests.solvers.test_warm import neighbour


@pytest.fixture(scope="module")
def standing(robot):
    problem = PostureProblem(robot, canonical_task("standing"), variant="III")
    return problem, problem.solve(seed=0)


def optimum_guess(sol: Solution, source: str = "test") -> InitialGuess:
    return InitialGuess(sol.x, sol.lam_g, sol.lam_x, source=source)


def zeros_guess(problem: PostureProblem) -> InitialGuess:
    """All-zero unit vectors: a worse merit than the random start's."""
    return InitialGuess(np.zeros(problem.stages[-1].nlp.n_variables), source="zeros")


def torso_zeroed(problem: PostureProblem, sol: Solution) -> InitialGuess:
    """The optimum with a zero torso frame: a better merit than the random start's, but 30+ iterations away."""
    x = sol.x.copy()
    for e in ("e1", "e2", "e3"):
        x[problem.stages[-1].nlp.variables[e]] = 0.0
    return InitialGuess(x, source="torso0")


def test_a_good_guess_is_solved_warm_and_recorded(standing):
    problem, sol = standing
    out = problem.solve(task=neighbour(problem.task), init=optimum_guess(sol), seed=1)
    assert out.success and out.start == "warm" and out.iterations <= 10
    assert out.guess["source"] == "test" and out.guess["fallback"] is False
    assert out.guess["total"]["iterations"] == out.iterations
    again = Solution.from_json(out.to_json())
    assert again.guess == out.guess


def test_a_guess_that_looks_worse_than_the_default_start_is_not_solved(standing):
    problem, _ = standing
    out = problem.solve(init=zeros_guess(problem), seed=0)
    random = problem.solve(seed=0)
    assert out.guess["selected"] == "default" and out.guess["tried"] == [] and out.start == "random"
    assert out.guess["default_merit"] < out.guess["merits"][0]
    assert out.iterations == random.iterations and out.objective == random.objective


def test_a_failed_guess_falls_back_on_the_random_start_and_counts_its_cost(robot, standing):
    _, sol = standing
    short = PostureProblem(robot, canonical_task("standing"), variant="III", ipopt_options={"max_iter": 5})
    out = short.solve(init=torso_zeroed(short, sol), seed=0)
    random = short.solve(seed=0)
    assert out.start == "random_fallback" and out.guess["fallback"] is True and out.guess["selected"] == 0
    assert "random fallback: the torso0 start ended with Maximum_Iterations_Exceeded" in out.status
    attempt = out.guess["attempt"]
    assert attempt["status"] == "Maximum_Iterations_Exceeded" and attempt["iterations"] == 5
    assert out.iterations == random.iterations + 5 and out.success == random.success
    assert out.guess["total"]["ipopt_time_s"] > random.stages[0]["ipopt_time_s"]


def test_without_fallback_a_failed_guess_is_a_failed_status(robot, standing):
    _, sol = standing
    short = PostureProblem(robot, canonical_task("standing"), variant="III", ipopt_options={"max_iter": 5})
    out = short.solve(init=torso_zeroed(short, sol), seed=0, fallback=False)
    assert not out.success and out.start == "cold" and out.guess["fallback"] is False
    assert out.guess["default_merit"] is None


def test_merit_selection_picks_the_optimum_over_a_bad_candidate(standing):
    problem, sol = standing
    out = problem.solve(init=[zeros_guess(problem), optimum_guess(sol)], seed=0)
    assert out.guess["selected"] == 1 and out.guess["tried"] == [1] and out.iterations <= 1
    m_zero, m_opt = out.guess["merits"]
    assert m_opt < m_zero
    assert out.guess["source"] == "test+zeros"


def test_select_all_solves_every_candidate_and_keeps_the_best(standing):
    problem, sol = standing
    pair = [zeros_guess(problem), optimum_guess(sol)]
    out = problem.solve(init=pair, seed=0, select="all")
    single = problem.solve(init=pair[0], seed=0, fallback=False)  # the zeros start, solved: it converges
    assert out.success and out.guess["tried"] == [1, 0] and out.guess["selected"] == 1
    assert out.iterations == single.iterations + problem.solve(init=pair[1]).iterations


def test_a_provider_object_is_asked_for_guesses(standing):
    problem, sol = standing
    calls = []

    class Memory:
        def guesses(self, problem, task):
            calls.append(task.name)
            return [optimum_guess(sol, "memory")]

    assert isinstance(Memory(), GuessProvider)
    out = problem.solve(init=Memory())
    assert calls == ["standing"] and out.guess["source"] == "memory" and out.success


def test_bad_guess_inputs_are_typed_errors(standing, robot):
    problem, sol = standing
    with pytest.raises(MolEnvError, match="not a known start"):
        named_provider("no-such-provider", robot)
    with pytest.raises(MolEnvError, match="not a known start"):
        problem.solve(init="no-such-provider")
    with pytest.raises(MolEnvError, match="an initial vector must hold"):
        problem.solve(init=InitialGuess(np.zeros(5)))
    with pytest.raises(MolEnvError, match="select must be"):
        problem.solve(init=optimum_guess(sol), select="best")

    class Empty:
        def guesses(self, problem, task):
            return []

    with pytest.raises(MolEnvError, match="one or more InitialGuess"):
        problem.solve(init=Empty())


def test_guess_jobs_in_the_batch_runner(standing):
    problem, sol = standing
    task = problem.task.to_dict()
    good = SolveJob.make("good", task, "III", 0, init=sol.x, init_lam_g=sol.lam_g, init_lam_x=sol.lam_x,
                         guess_source="test")  # fmt: skip
    bad = SolveJob.make("bad", task, "III", 0, init=np.zeros(sol.x.size), guess_source="zeros")
    check_jobs([good, bad])
    rec_good, rec_bad = solve_job(good), solve_job(bad)
    assert rec_good["success"] and rec_good["start"] == "warm" and rec_good["guess"]["source"] == "test"
    assert rec_bad["success"] and rec_bad["start"] == "random" and rec_bad["guess"]["selected"] == "default"
    assert rec_bad["ipopt_time_s"] == pytest.approx(rec_bad["guess"]["total"]["ipopt_time_s"])
    plain = SolveJob.make("plain", task, "III", init=sol.x, init_lam_g=sol.lam_g, init_lam_x=sol.lam_x)
    assert solve_job(plain)["start"] == "warm"


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"init_lam_x": None}, "both init_lam_g and init_lam_x"),
        ({"init_lam_g": [0.0] * 3}, "init_lam_g must hold"),
        ({"seed": None}, "needs an int seed"),
        ({"init": None}, "need an init vector"),
    ],
)
def test_malformed_guess_jobs_are_refused(standing, changes, match):
    problem, sol = standing
    fields = {"seed": 0, "init": sol.x, "init_lam_g": sol.lam_g, "init_lam_x": sol.lam_x, "guess_source": "test"}
    job = SolveJob.make("j", problem.task.to_dict(), "III", **(fields | changes))
    with pytest.raises(InvalidJobError, match=match):
        check_jobs([job])


class _Counts:
    """Counts `PostureProblem.solve` calls and `Solution` assemblies while it is installed."""

    def __init__(self, monkeypatch: pytest.MonkeyPatch) -> None:
        import solvers.problem as problem_module

        self.solves = self.assemblies = 0
        real_solve, real_assemble = PostureProblem.solve, problem_module.assemble_solution

        def solve(problem, *args, **kwargs):
            self.solves += 1
            return real_solve(problem, *args, **kwargs)

        def assemble(*args, **kwargs):
            self.assemblies += 1
            return real_assemble(*args, **kwargs)

        monkeypatch.setattr(PostureProblem, "solve", solve)
        monkeypatch.setattr(problem_module, "assemble_solution", assemble)


def test_a_learned_solve_enters_solve_once_and_builds_its_result_once(robot, monkeypatch):
    problem = PostureProblem(robot, canonical_task("standing"), variant="III")
    counts = _Counts(monkeypatch)
    sol = problem.solve(init="learned", seed=0)
    assert sol.success and sol.start == "warm" and sol.guess["source"] == "learned"
    assert (counts.solves, counts.assemblies) == (1, 1)  # the start is the joint-limited stage: one run, one result


def test_a_fallback_runs_in_the_same_solve_call(robot, monkeypatch):
    """A failed learned start, then the random fallback: still one `solve` call. The failed attempt is never
    assembled; the fallback's run is, once for its result and once per stage it went on from (the stage-II
    posture that starts stage I)."""
    problem = PostureProblem(robot, canonical_task("standing"), variant="III", ipopt_options={"max_iter": 3})
    counts = _Counts(monkeypatch)
    sol = problem.solve(init="learned", seed=0)
    assert sol.start == "random_fallback" and sol.guess["fallback"] is True
    assert sol.iterations == sol.guess["total"]["iterations"] > sol.guess["attempt"]["iterations"]
    assert (counts.solves, counts.assemblies) == (1, len(sol.stages))


def test_a_solve_leaves_the_problem_as_it_was(robot, standing):
    """The problem keeps its task, options and NLPs; only the stages' caches (warm instance, merit function)
    may be built on first use."""
    problem, sol = standing
    before = (problem.task, dict(problem.ipopt_options), [s.nlp for s in problem.stages], problem.n_builds)
    problem.solve(task=neighbour(problem.task, 0.02), init=sol)
    problem.solve(init="learned", seed=1)
    after = (problem.task, dict(problem.ipopt_options), [s.nlp for s in problem.stages], problem.n_builds)
    assert all(a is b or a == b for a, b in zip(before, after, strict=True))


def test_a_solution_records_the_wall_times_of_its_steps(robot, standing):
    problem, _ = standing
    sol = problem.solve(init="learned", seed=2)
    t = sol.timings
    assert set(t) == {"plan_s", "predict_s", "select_s", "stages_s"}
    assert t["plan_s"] >= t["predict_s"] + t["select_s"] and min(t.values()) > 0
    assert t["stages_s"] >= sol.ipopt_time_s
    assert set(problem.solve(seed=0).timings) == {"plan_s", "stages_s"}
    assert Solution.from_json(sol.to_json()).timings == t


def test_solve_batch_predicts_every_start_in_one_call(robot, monkeypatch):
    """`solve_batch` asks the network once for all tasks (its per-task `guesses` is never called) and solves
    each from its prediction, with the call's share as the prediction time; a provider without `predictions`
    is asked task by task."""
    from solvers.tasks.sampling import TaskSampler
    from training.guessers import LearnedGuesser

    sampler = TaskSampler("standing", "default", robot)
    tasks = [sampler.sample(np.random.default_rng([3, i])) for i in range(4)]
    problem = PostureProblem(robot, tasks[0], variant="III")
    calls = {"batched": 0}
    real = LearnedGuesser.predictions

    def counted(self, problem, tasks):
        calls["batched"] += 1
        return real(self, problem, tasks)

    monkeypatch.setattr(LearnedGuesser, "predictions", counted)
    monkeypatch.setattr(LearnedGuesser, "guesses", lambda *a: pytest.fail("per-task prediction in a batch"))
    sols = problem.solve_batch(tasks, init="learned", seeds=[0, 1, 2, 3])
    assert calls["batched"] == 1 and all(s.success and s.guess["source"] == "learned" for s in sols)
    shares = {s.timings["predict_s"] for s in sols}
    assert len(shares) == 1 and shares.pop() > 0
    with pytest.raises(pytest.fail.Exception, match="per-task prediction"):  # the one-task path does call it
        problem.solve(task=tasks[0], init="learned", seed=0)


def test_solve_batch_checks_its_seeds(robot, standing):
    problem, _ = standing
    with pytest.raises(MolEnvError, match="one seed per task: 2 tasks, 1 seeds"):
        problem.solve_batch([problem.task, problem.task], init="random", seeds=[0])
    sols = problem.solve_batch([problem.task, problem.task], init="random", seeds=[0, 0])
    assert sols[0].iterations == sols[1].iterations and sols[0].start == "random"
