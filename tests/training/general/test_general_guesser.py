"""The shipped general model as a guess provider: every structure gets a guess, a never-seen structure is
solved from it, what it cannot serve (another robot, the joint model) falls back on the default start, and the
entry point `general` that pyproject.toml declares works by name, in Python and from the command line."""

from __future__ import annotations

import os
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import tomllib

from solvers import PostureProblem, coman, make_problem
from solvers import starts as starts_module
from solvers.errors import GuessUnavailableError
from tests.solvers.test_never_refused import feet_and_one_hand_on_a_wall
from training.general.structures import HELD_OUT_STRUCTURES, sample_structure
from training.pretrained import general_provider

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def general():
    return general_provider(coman())


def test_a_structure_no_model_saw_gets_a_general_guess_and_is_solved(general):
    task = feet_and_one_hand_on_a_wall()  # the per-family models refuse it (tests/solvers/test_never_refused.py)
    problem = PostureProblem(coman(), task, variant="III")
    sol = problem.solve(init=general, seed=0)
    assert sol.success and sol.start == "warm" and sol.guess["source"] == "general"
    assert sol.guess["selected"] == 0 and sol.guess["merits"][0] < sol.guess["default_merit"]
    for name in HELD_OUT_STRUCTURES:
        t = sample_structure(name, np.random.default_rng(11))
        (g,) = general.guesses(PostureProblem(coman(), t, variant="III"), t)
        assert np.all(np.isfinite(g.x)) and g.lam_g is not None


def test_batched_predictions_are_the_single_ones(general):
    tasks = [sample_structure("wall_right", np.random.default_rng(i)) for i in range(3)]
    problem = PostureProblem(coman(), tasks[0], variant="III")
    batch = general.predictions(problem, tasks)
    for task, pred in zip(tasks, batch, strict=True):
        np.testing.assert_allclose(pred.guesses[0].x, general.guesses(problem, task)[0].x, atol=1e-6)


def test_what_it_cannot_serve_falls_back_on_the_default_start():
    robot = coman()
    heavier = replace(robot, torso=replace(robot.torso, mass=robot.torso.mass * 1.1))
    with pytest.raises(GuessUnavailableError):
        general_provider(heavier)
    task = feet_and_one_hand_on_a_wall()
    joint = make_problem(robot, task, variant="II", model="joint")
    sol = joint.solve(init=general_provider(robot), seed=0)
    assert sol.start == "random_fallback" and "general model" in sol.guess["unavailable"]


def _dist_info(tmp_path: Path) -> Path:
    """A distribution `mol_env` whose entry points are pyproject.toml's, found before the installed one."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    groups = project["project"]["entry-points"]
    info = tmp_path / "mol_env-0.1.0.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: mol_env\nVersion: 0.1.0\n")
    text = "".join(f"[{g}]\n" + "".join(f"{k} = {v}\n" for k, v in eps.items()) + "\n" for g, eps in groups.items())
    (info / "entry_points.txt").write_text(text)
    return tmp_path


def test_the_declared_entry_point_serves_init_general_by_name(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(_dist_info(tmp_path)))
    monkeypatch.setattr(starts_module, "_PROVIDERS", {})
    assert "general" in starts_module.registered_providers()
    task = feet_and_one_hand_on_a_wall()
    sol = PostureProblem(coman(), task, variant="III").solve(init="general", seed=0)
    assert sol.success and sol.guess["source"] == "general" and sol.start == "warm"


def test_the_cli_solves_an_unseen_structure_with_init_general(tmp_path):
    import json
    import subprocess

    path = tmp_path / "task.json"
    path.write_text(json.dumps(feet_and_one_hand_on_a_wall().to_dict()))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(_dist_info(tmp_path / "meta")), str(ROOT)]))
    cmd = [sys.executable, "-m", "eval.cli", "solve", "--task-file", str(path), "--init", "general"]
    res = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT, timeout=120)
    assert res.returncode == 0, res.stderr
    assert "warm start" in res.stdout and "Solve_Succeeded" in res.stdout
