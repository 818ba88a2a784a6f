"""A predicted start that cannot serve a task or robot never refuses the solve: the default start runs and the
solution says why; `strict=True` (`--strict`) raises instead."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from solvers import PostureProblem, Task, canonical_task, coman, contact
from solvers.errors import GuessUnavailableError
from tests.eval.cli_run import assert_one_line_error, run_cli


def feet_and_one_hand_on_a_wall() -> Task:
    """A contact structure of none of the six families: both feet on the ground, the right hand on a wall."""
    limbs = dict(canonical_task("standing").limbs)
    limbs["rarm"] = contact((0.25, -0.25, 0.9), normal=(0.0, 1.0, 0.0), sagittal=(1.0, 0.0, 0.0), friction=0.8)
    return Task("wall_lean", limbs, "feet on the ground, right hand on a wall")


def test_a_structure_no_family_has_is_served_by_the_general_network():
    """The shipped `learned`: the per-family heads, and the general network (`LearnedGuesser.cover`) for the
    structures no family has; the default start stays in the merit selection."""
    task = feet_and_one_hand_on_a_wall()
    problem = PostureProblem(coman(), task, variant="III")
    sol = problem.solve(init="learned", seed=0)
    assert sol.success and sol.start == "warm" and sol.guess["source"] == "general"
    assert sol.guess["selected"] == 0 and sol.guess["merits"][0] < sol.guess["default_merit"]
    assert "unavailable" not in sol.guess
    assert (sol.iterations, sol.objective) == (
        (s := problem.solve(init="general", seed=0)).iterations,
        s.objective,
    )


def test_a_structure_the_family_heads_alone_never_saw_is_solved_from_the_default_start():
    from training.pretrained import learned_provider

    task = feet_and_one_hand_on_a_wall()
    problem = PostureProblem(coman(), task, variant="III")
    heads = learned_provider(general=False)
    sol = problem.solve(init=heads, seed=0)
    reference = problem.solve(init="random", seed=0)
    assert sol.success and sol.start == "random_fallback"
    assert "structure of none of the families" in sol.guess["unavailable"] and "unavailable" in sol.status
    assert (sol.iterations, sol.objective) == (reference.iterations, reference.objective)  # the default start
    with pytest.raises(GuessUnavailableError, match="structure of none of the families"):
        problem.solve(init=heads, seed=0, strict=True)


def test_a_robot_the_model_was_not_trained_for_is_solved_from_the_default_start():
    robot = coman()
    heavier = replace(robot, torso=replace(robot.torso, mass=robot.torso.mass * 1.1))
    problem = PostureProblem(heavier, canonical_task("standing"), variant="III")
    sol = problem.solve(init="learned", seed=1)
    assert sol.success and sol.start == "random_fallback" and "robot" in sol.guess["unavailable"]
    with pytest.raises(GuessUnavailableError):
        problem.solve(init="learned", seed=1, strict=True)
    batch = problem.solve_batch([problem.task], init="learned", seeds=[1])
    assert batch[0].start == "random_fallback" and batch[0].objective == sol.objective


def test_the_cli_solves_an_unseen_structure_with_learned_and_refuses_it_with_strict(tmp_path):
    """Served by the shipped model's general network; a model folder with the family heads only (no `general/`)
    solves it from the default start, and `--strict` refuses it there."""
    import shutil

    from training.pretrained import MEMORY_FILE, NETWORK_FILE, PRETRAINED_DIR, TRAIN_FILE

    path = tmp_path / "task.json"
    path.write_text(json.dumps(feet_and_one_hand_on_a_wall().to_dict()))
    res = run_cli("solve", "--task-file", str(path), "--init", "learned", "--json", str(tmp_path / "sol.json"))
    assert res.returncode == 0, res.stderr
    saved = json.loads((tmp_path / "sol.json").read_text())
    assert saved["success"] and saved["guess"]["source"] == "general" and "unavailable" not in saved["guess"]
    heads = tmp_path / "heads"
    heads.mkdir()
    for name in (NETWORK_FILE, MEMORY_FILE, TRAIN_FILE):
        shutil.copy(PRETRAINED_DIR / name, heads / name)
    res = run_cli("solve", "--task-file", str(path), "--init", "learned", "--model", str(heads))
    assert res.returncode == 0, res.stderr
    assert "random_fallback start" in res.stdout
    res = run_cli("solve", "--task-file", str(path), "--init", "learned", "--model", str(heads), "--strict")
    assert "structure of none of the families" in assert_one_line_error(res)
