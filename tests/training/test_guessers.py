"""The learned and nearest-neighbour guess providers on real solves."""

from __future__ import annotations

import numpy as np
import pytest

from mol_env.encoding import encode_task
from solvers import coman
from solvers.errors import MolEnvError
from solvers.problem import PostureProblem
from solvers.tasks.sampling import TaskSampler
from training.guessers import LearnedGuesser, NearestNeighbourGuesser, family_of
from training.model import NetConfig
from training.train import TrainConfig, train_network


@pytest.fixture(scope="module")
def learned(arrays) -> LearnedGuesser:
    result = train_network(arrays, NetConfig(hidden=(64, 64)), TrainConfig(epochs=150, patience=150), progress=False)
    return LearnedGuesser(result.net)


def fresh_tasks(family: str, n: int, ranges: str = "default"):
    return [TaskSampler(family, ranges).sample(np.random.default_rng([123, 0, i])) for i in range(n)]


def test_knn_returns_the_stored_optimum_of_a_training_task(problems, arrays):
    knn = NearestNeighbourGuesser(arrays, k=2)
    task = TaskSampler("standing").sample(np.random.default_rng([0, 0, 0]))  # task 0 of the fixture
    fam, idx = knn.neighbours(task)
    assert fam == "standing" and idx[0] == 0 and len(idx) == 2
    np.testing.assert_allclose(arrays["standing"].encoding[0], encode_task(task))
    sol = problems["standing"].solve(task=task, init=knn, seed=0)
    assert sol.success and sol.start == "warm" and sol.iterations <= 2 and sol.guess["candidates"] == 2


@pytest.mark.parametrize("family", ["standing", "quadruped_sym"])
def test_learned_starts_are_used_and_never_worse_in_success_than_random(problems, learned, family):
    used, fewer = 0, 0
    for k, task in enumerate(fresh_tasks(family, 3)):
        rnd = problems[family].solve(task=task, seed=k)
        out = problems[family].solve(task=task, init=learned, seed=k)
        assert out.success >= rnd.success, (out.status, rnd.status)
        assert out.guess["source"] == "learned"
        used += out.guess["selected"] != "default" and out.start != "random_fallback" and out.success
        fewer += out.iterations < rnd.iterations
    assert used >= 2 and fewer >= 2  # the prediction itself solved, in fewer iterations, on most tasks


def test_primal_only_guesses_and_a_stage_without_joint_limits(learned, arrays):
    task = fresh_tasks("standing", 1)[0]
    problem_ii = PostureProblem(coman(), task, "II")  # no joint-limited stage: the posture blocks are copied
    (guess,) = learned.guesses(problem_ii, task)
    assert guess.x.size == problem_ii.stages[0].nlp.n_variables and guess.lam_g is None
    assert problem_ii.solve(init=learned, seed=0).success
    primal = LearnedGuesser(learned.net, primal_only=True)
    assert primal.guesses(PostureProblem(coman(), task, "III"), task)[0].lam_g is None


def test_a_task_of_an_unknown_family_is_a_clear_error(learned, arrays):
    other = TaskSampler("pick_object").nominal
    with pytest.raises(MolEnvError, match="structure of none of the families"):
        family_of(other, learned.families)
    with pytest.raises(MolEnvError, match="k must be"):
        NearestNeighbourGuesser(arrays, k=0)


def test_combined_candidates_are_chosen_by_merit(problems, learned, arrays):
    from training.guessers import CombinedGuesser

    both = CombinedGuesser(learned, NearestNeighbourGuesser(arrays), source="learned+knn")
    task = TaskSampler("standing").sample(np.random.default_rng([0, 0, 1]))  # a stored task: knn is exact
    out = problems["standing"].solve(task=task, init=both, seed=0)
    assert out.guess["candidates"] == 2 and out.guess["source"] == "learned+knn"
    assert out.guess["selected"] == int(np.argmin(out.guess["merits"])) and out.success


def test_each_canonical_task_gets_its_own_familys_head():
    from solvers import canonical_task, canonical_task_names
    from solvers.tasks.sampling import family_names
    from training.guessers import families_of

    for name in canonical_task_names():  # quadruped_sym, quadruped_asym and stairs_walls share one structure
        assert families_of(canonical_task(name), family_names()) == [name]
    task = canonical_task("stairs_walls")
    other = type(task)("unnamed", task.limbs)  # no family, no family name: every head of the structure
    assert families_of(other, family_names()) == ["quadruped_sym", "quadruped_asym", "stairs_walls"]
    assert families_of(other, ["stairs_walls", "standing"]) == ["stairs_walls"]
