"""The perturbation study (Fig. 6): the nominal start, what "10 %" means, and the summary at small N."""

from __future__ import annotations

import numpy as np
import pytest

from eval.study.convergence import UNIQUE_STD
from eval.study.perturbation import (
    DEFAULT_SCALE,
    PERTURBATION_SCHEMA,
    nominal_posture,
    perturbation_jobs,
    perturbed,
    run_perturbation,
    start_vector,
)
from solvers import MolEnvError, build_posture_nlp, canonical_task, coman
from solvers.joint.coordinates import N_BASE, limb_vectors, torso_rotation
from solvers.joint.nlp import build_joint_nlp
from solvers.robots.model import LIMB_NAMES
from solvers.vector.initial import base_box, random_initial_guess
from tests.eval.cli_run import assert_one_line_error, run_cli


def test_the_nominal_start_is_one_posture_for_both_models() -> None:
    robot, task = coman(), canonical_task("single_support")
    nominal = nominal_posture(robot, task, seed=0)
    nlp = build_posture_nlp(robot, task, joint_limits=False)
    assert np.array_equal(
        start_vector(nominal, nlp, "vector"), random_initial_guess(nlp, robot, task, np.random.default_rng(0))
    )
    joint = build_joint_nlp(robot, task, joint_limits=False)
    q = joint.variables.get(start_vector(nominal, joint, "joint"), "q")
    R = torso_rotation(q[3:6], np)
    assert np.allclose(R, nominal.frame, atol=1e-12) and np.allclose(q[:3], nominal.base)
    for i, n in enumerate(LIMB_NAMES):
        x1, x2, _ = limb_vectors(R, q[N_BASE + 4 * i : N_BASE + 4 * i + 4], np)
        assert np.allclose(x1, nominal.limbs[n][0], atol=1e-12) and np.allclose(x2, nominal.limbs[n][1], atol=1e-12)
    bounded = build_joint_nlp(robot, task, joint_limits=True)  # variant I: the start is put into the ranges
    x = start_vector(nominal, bounded, "joint")
    assert np.all(x >= bounded.lbx - 1e-12) and np.all(x <= bounded.ubx + 1e-12)


def test_ten_percent() -> None:
    """Each base coordinate moves by at most 10 % of the random-start box, each entry of the torso frame and of
    every segment vector by about 10 % of a unit length, and the frame and vectors stay orthonormal / unit."""
    robot, task = coman(), canonical_task("stairs_walls")
    lo, hi = base_box(robot, task)
    box = (hi - lo) / robot.height
    nominal = nominal_posture(robot, task, seed=3)
    moves = []
    for k in range(50):
        p = perturbed(nominal, box, np.random.default_rng([3, k]), 0.1)
        assert np.all(np.abs(p.base - nominal.base) <= 0.1 * box + 1e-15)
        assert np.allclose(p.frame.T @ p.frame, np.eye(3)) and np.linalg.det(p.frame) == pytest.approx(1.0)
        for n, (x1, x2) in p.limbs.items():
            assert np.linalg.norm(x1) == pytest.approx(1.0) and np.linalg.norm(x2) == pytest.approx(1.0)
            moves.append(np.abs(x1 - nominal.limbs[n][0]).max())
        moves.append(np.abs(p.frame - nominal.frame).max())
    assert 0.03 < np.median(moves) < 0.2 and max(moves) < 0.35  # about 10 %, re-normalisation adds a little
    same = perturbed(nominal, box, np.random.default_rng(0), 0.0)
    assert np.allclose(same.base, nominal.base) and np.allclose(same.frame, nominal.frame)
    again = perturbation_jobs(["standing"], ["vector", "joint"], ["III"], 3)
    assert [j.id for j in again] == [f"{m}/III/standing/{k}" for k in range(3) for m in ("vector", "joint")]
    assert again[0].init == perturbation_jobs(["standing"], ["vector"], ["III"], 1)[0].init  # deterministic


def test_perturbation_summary_vector_unchanged_joint_jumps() -> None:
    summary = run_perturbation(
        ["standing", "quadruped_sym"], variants=("III",), trials=6, backend="serial", progress=False
    )
    assert summary["schema"] == PERTURBATION_SCHEMA and summary["settings"]["scale"] == 0.1
    runs = {(r["model"], r["variant"]): r["tasks"] for r in summary["runs"]}
    for rows in runs.values():
        for row in rows.values():
            assert row["trials"] == 6 and {
                "success_rate",
                "best_rate",
                "unique",
                "max_std",
                "median_time_s",
                "p90_time_s",
                "median_iterations",
                "best_seed",
            } <= set(row)
    vector, joint = runs[("vector", "III")], runs[("joint", "III")]
    assert vector["standing"]["unique"] and vector["standing"]["max_std"] < UNIQUE_STD
    assert not joint["standing"]["unique"]  # the paper's Fig. 6: joint space jumps between minima
    assert joint["standing"]["distinct_objectives"] >= 2 and joint["standing"]["best_rate"] < 1.0
    assert joint["quadruped_sym"]["unique"]
    assert set(summary["ratios"]["III"]) == {"standing", "quadruped_sym"}


def test_bad_perturbation_input() -> None:
    with pytest.raises(MolEnvError, match="trials"):
        perturbation_jobs(["standing"], ["vector"], ["II"], 0)
    with pytest.raises(MolEnvError, match="scale"):
        perturbation_jobs(["standing"], ["vector"], ["II"], 1, scale=2.0)
    with pytest.raises(MolEnvError, match="model"):
        perturbation_jobs(["standing"], ["quaternion"], ["II"], 1)
    bad_scale = run_cli("study", "perturbation", "--trials", "1", "--scale", "1.5")  # typer's own range check
    assert bad_scale.returncode == 2 and "Invalid value for '--scale'" in bad_scale.stderr
    line = assert_one_line_error(run_cli("study", "perturbation", "--trials", "1", "--variant", "IV"))
    assert line == "error: --variant must be I, II or III, got ['IV']"


def test_perturbation_command(tmp_path) -> None:
    out = tmp_path / "p.json"
    r = run_cli(
        "study",
        "perturbation",
        "--trials",
        "1",
        "--task",
        "single_support",
        "--model",
        "joint",
        "--variant",
        "II",
        "--backend",
        "serial",
        "--json",
        str(out),
    )
    assert r.returncode == 0, r.stderr
    assert "single_support" in r.stdout and PERTURBATION_SCHEMA in out.read_text()


def test_the_perturbation_is_ten_percent_exactly() -> None:
    """Trial k reproduced by hand from the module docstring, draws in its order from default_rng([seed, k]):
    b' = b + 0.1 (hi − lo) U(−1, 1)³; R' = the polar factor (nearest rotation) of R + 0.1 U(−1, 1)^{3×3};
    x' = normalise(x + 0.1 U(−1, 1)³) for x1 then x2 of each limb. Over 200 trials the largest base move on
    each axis comes within 3 % of the bound 0.1 (hi − lo) (a uniform draw's maximum of 200 is > 0.97 with
    probability 1 − 0.985^200 > 0.95 per axis; measured here: above 0.99 on every axis), so 5 % or 20 % fails."""
    from scipy.linalg import polar

    assert DEFAULT_SCALE == 0.1
    robot, task = coman(), canonical_task("quadruped_asym")
    lo, hi = base_box(robot, task)
    box = (hi - lo) / robot.height
    nominal = nominal_posture(robot, task, seed=4)
    largest = np.zeros(3)
    for k in range(200):
        p = perturbed(nominal, box, np.random.default_rng([4, k]))
        rng = np.random.default_rng([4, k])
        assert np.allclose(p.base, nominal.base + 0.1 * box * rng.uniform(-1, 1, 3), rtol=0, atol=1e-15)
        frame = polar(nominal.frame + 0.1 * rng.uniform(-1, 1, (3, 3)))[0]
        assert np.allclose(p.frame, frame, rtol=0, atol=1e-12)
        for n in LIMB_NAMES:
            for x, x_new in zip(nominal.limbs[n], p.limbs[n], strict=True):
                y = x + 0.1 * rng.uniform(-1, 1, 3)
                assert np.allclose(x_new, y / np.linalg.norm(y), rtol=0, atol=1e-15)
        largest = np.maximum(largest, np.abs(p.base - nominal.base) / (0.1 * box))
    assert np.all(largest <= 1.0 + 1e-12) and np.all(largest > 0.97), largest
