"""`solvers.vector.feasible.feasible_guess`: a perturbed start projected onto the vector NLP's equalities."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import solvers.vector.feasible as feasible
from solvers import PostureProblem, canonical_task, canonical_task_names
from solvers.ipopt import violations
from solvers.robots.kinematics import root_and_middle_angles
from solvers.vector.feasible import feasible_guess

EQ_TOL = 1e-9


def equality_rows(nlp) -> np.ndarray:
    return np.flatnonzero(nlp.lbg == nlp.ubg)


def perturbed(x: np.ndarray, nlp, seed: int, scale: float = 2e-2) -> np.ndarray:
    """`x` with noise of `scale` on every variable (unit vectors re-normalised: a prediction's errors)."""
    out = x + scale * np.random.default_rng(seed).standard_normal(x.size)
    for name, sl in nlp.variables.blocks.items():
        if name.split(".")[-1] in ("e1", "e2", "e3", "x1", "x2", "y1", "z1"):
            out[sl] /= np.linalg.norm(out[sl])
    return out


@pytest.fixture(scope="module")
def optima(robot):
    """Per canonical task: (variant III problem, its joint-limited optimum vector, parameters)."""
    out = {}
    for name in canonical_task_names():
        pb = PostureProblem(robot, canonical_task(name), "III")
        sol = pb.solve(seed=0)
        assert sol.success, (name, sol.status)
        out[name] = (pb, sol.x, pb.parameters())
    return out


@pytest.mark.parametrize("name", canonical_task_names())
def test_projection_satisfies_every_equality(robot, optima, name):
    pb, x, p = optima[name]
    stage = pb.stages[-1]
    rows = equality_rows(stage.nlp)
    guess = perturbed(x, stage.nlp, seed=1)
    _, before = violations(stage, guess, p)
    assert before[rows].max() > 1e-4  # the check below can fail: the guess misses the equalities
    projected = feasible_guess(stage.nlp, robot, pb.task, guess)
    _, after = violations(stage, projected, p)
    assert after[rows].max() <= EQ_TOL, {
        n: float(after[sl].max()) for n, sl in stage.nlp.constraints.blocks.items() if after[sl].max() > EQ_TOL
    }
    assert np.abs(projected - x).max() < 0.5  # a projection, not a new posture


def test_a_broken_swivel_leaves_the_targets_missed(robot, optima, monkeypatch):
    pb, x, p = optima["quadruped_sym"]
    stage = pb.stages[-1]
    guess = perturbed(x, stage.nlp, seed=2)
    monkeypatch.setattr(feasible, "_swivel", lambda root, target, limb, H, x1, x2, y1, lower=None: (x1, x2, y1))
    _, after = violations(stage, feasible_guess(stage.nlp, robot, pb.task, guess), p)
    task_rows = [stage.nlp.constraints[f"{n}.task"] for n in ("rleg", "lleg", "rarm", "larm")]
    assert max(after[sl].max() for sl in task_rows) > 1e-3


@pytest.mark.parametrize("name", ["standing", "quadruped_sym"])
def test_projection_keeps_the_optimum_and_its_knee_sides(robot, optima, name):
    pb, x, _ = optima[name]
    nlp = pb.stages[-1].nlp
    V = nlp.variables
    projected = feasible_guess(nlp, robot, pb.task, x)
    assert np.abs(projected - x).max() < 1e-4  # the optimum is feasible to IPOPT's tolerance already
    guess = feasible_guess(nlp, robot, pb.task, perturbed(x, nlp, seed=3, scale=5e-3))
    frame = np.stack([V.get(guess, f"e{i}") for i in (1, 2, 3)])
    for n in ("rleg", "lleg", "rarm", "larm"):
        x1, y1, x2 = (V.get(guess, f"{n}.{b}") for b in ("x1", "y1", "x2"))
        angles = root_and_middle_angles(frame, x1, y1, x2)
        middle = robot.limbs[n].middle
        assert middle.lower - 0.05 <= angles["middle"] <= middle.upper + 0.05, (n, angles)


def test_out_of_reach_target_gets_a_straight_limb(robot, optima):
    pb, x, _ = optima["standing"]
    nlp = pb.stages[-1].nlp
    lt = pb.task.limbs["rleg"]
    moved = replace(lt, target=tuple(float(v) for v in np.asarray(lt.point) + np.array([0.0, 0.0, -2.0])))
    task = replace(pb.task, limbs={**pb.task.limbs, "rleg": moved})
    out = feasible_guess(nlp, robot, task, x, forces=False)
    x1, x2 = nlp.variables.get(out, "rleg.x1"), nlp.variables.get(out, "rleg.x2")
    assert np.allclose(x1, x2) and abs(np.linalg.norm(x1) - 1.0) < 1e-12


def test_joint_model_and_wrong_size(robot):
    pb = PostureProblem(robot, canonical_task("standing"), "I", model="joint")
    nlp = pb.stages[-1].nlp
    x = pb.random_start(seed=0)
    assert np.array_equal(feasible_guess(nlp, robot, pb.task, x), x)
    with pytest.raises(ValueError):
        feasible_guess(nlp, robot, pb.task, x[:-1])
