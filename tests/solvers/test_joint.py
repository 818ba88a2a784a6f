"""The joint-space model: conventions, joint limits as bounds, variants I/II/III, the shared optima with the
vector model, statics."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from solvers import MolEnvError, PostureProblem, Solution, canonical_task, canonical_task_names, make_problem
from solvers.joint.coordinates import (
    JOINT_ORDER,
    N_BASE,
    N_Q,
    coordinates_from_vectors,
    limb_vectors,
    torso_rotation,
)
from solvers.joint.initial import into_bounds, random_joint_guess
from solvers.joint.nlp import build_joint_nlp
from solvers.joint.problem import JointPostureProblem
from solvers.robots.kinematics import range_violations, root_and_middle_angles
from solvers.robots.model import LIMB_NAMES
from tests.solvers.joint_cache import best, iii_solutions
from tests.solvers.statics_check import statics_failures

SEEDS = range(5)
OBJECTIVE_TOL = 1e-5  # normalised objective; both models stop at IPOPT's tol 1e-6


def test_forward_kinematics_follows_the_robot_conventions():
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform(-1.2, 1.2, 7)
        R = torso_rotation(q[:3], np)
        x1, x2, y1 = limb_vectors(R, q[3:], np)
        angles = root_and_middle_angles(R.T, x1, y1, x2)
        assert np.allclose([angles[k] for k in ("root_pitch", "root_roll", "root_yaw", "middle")], q[3:])
        limbs = {n: (x1, y1, x2) for n in LIMB_NAMES}
        assert np.allclose(coordinates_from_vectors(R.T, limbs)[:7], q)


def test_random_start_is_a_valid_posture_in_the_targets_box(robot):
    task = canonical_task("stairs_walls")
    problem = JointPostureProblem(robot, task)
    x = random_joint_guess(problem.nlp, robot, task, np.random.default_rng(0))
    assert x.size == problem.nlp.n_variables and problem.nlp.variables.get(x, "q").size == N_Q
    zero = JointPostureProblem(robot, task, ipopt_options={"max_iter": 0}).solve(init=x)
    pts = np.array([task.limbs[n].point for n in LIMB_NAMES if task.limbs[n].mode != "free"])
    assert np.all(zero.base >= pts.min(axis=0) - [robot.height / 2, robot.height / 2, 0] - 1e-9)
    assert np.all(zero.base <= pts.max(axis=0) + [robot.height / 2, robot.height / 2, robot.height] + 1e-9)
    for ls in zero.limbs.values():
        assert np.allclose(np.linalg.norm(ls.directions, axis=1), 1.0)


@pytest.mark.parametrize("name", canonical_task_names())
def test_joint_and_vector_models_share_the_best_objective(robot, name):
    task = canonical_task(name)
    joint = [JointPostureProblem(robot, task).solve(seed=s) for s in SEEDS]
    vector_problem = PostureProblem(robot, task, variant="II")
    vector = [vector_problem.solve(seed=s) for s in SEEDS]
    solved = [s for s in joint if s.success]
    assert len(solved) >= 3, [s.status for s in joint]
    best_joint = min(s.objective for s in solved)
    best_vector = min(s.objective for s in vector if s.success)
    assert abs(best_joint - best_vector) < OBJECTIVE_TOL, (best_joint, best_vector)
    for sol in solved:
        data = json.loads(sol.to_json())
        assert data["model"] == "joint" and data["variant"] == "II"
        assert statics_failures(data) == []
        assert Solution.from_dict(data).model == "joint"
    for sol in vector:  # agreement of two models on shared terms is no physics check: each is checked alone
        if sol.success:
            assert statics_failures(json.loads(sol.to_json())) == []


def test_variant_i_bounds_are_the_robot_ranges(robot):
    task = canonical_task("standing")
    limited = build_joint_nlp(robot, task, joint_limits=True)
    free = build_joint_nlp(robot, task, joint_limits=False)
    q = limited.variables["q"]
    lo, hi = limited.lbx[q], limited.ubx[q]
    for k, n in enumerate(LIMB_NAMES):
        for i, joint in enumerate(JOINT_ORDER):
            rng = robot.limbs[n].ranges[joint]
            assert (lo[N_BASE + 4 * k + i], hi[N_BASE + 4 * k + i]) == (rng.lower, rng.upper), (n, joint)
    assert np.all(np.isinf(lo[3:N_BASE])) and np.all(np.isinf(free.lbx[q][3:]))  # orientation, II: unbounded
    assert limited.n_variables == free.n_variables and limited.n_constraints == free.n_constraints


def test_into_bounds_wraps_to_the_same_posture_then_clips(robot):
    nlp = build_joint_nlp(robot, canonical_task("standing"), joint_limits=True)
    q = nlp.variables["q"]
    lo, hi = nlp.lbx[q][N_BASE:], nlp.ubx[q][N_BASE:]
    inside = (lo + hi) / 2
    x = np.zeros(nlp.n_variables)
    x[q.start + N_BASE : q.stop] = inside + 2 * np.pi * np.array([1, -1, 2, 0] * 4)
    assert np.allclose(into_bounds(nlp, x)[q][N_BASE:], inside)  # the same angles, shifted by 2πk
    x[q.start + N_BASE : q.stop] = hi + 0.3
    assert np.allclose(into_bounds(nlp, x)[q][N_BASE:], hi)


def test_variant_i_random_start_is_the_variant_ii_draw_put_into_the_ranges(robot):
    task = canonical_task("pick_object")
    limited = build_joint_nlp(robot, task, joint_limits=True)
    free = build_joint_nlp(robot, task, joint_limits=False)
    for seed in range(10):
        x1 = random_joint_guess(limited, robot, task, np.random.default_rng(seed))
        x2 = random_joint_guess(free, robot, task, np.random.default_rng(seed))
        assert np.all(x1 >= limited.lbx) and np.all(x1 <= limited.ubx)
        assert np.allclose(x1, into_bounds(limited, x2))


def test_variant_i_solves_within_the_ranges(robot):
    problem = JointPostureProblem(robot, canonical_task("single_support"), variant="I")
    sol = problem.solve(seed=0)
    assert sol.success, sol.status
    assert [s["joint_limits"] for s in sol.stages] == [True] and sol.variant == "I" and sol.model == "joint"
    assert all(ls.range_violations == {} for ls in sol.limbs.values())


@pytest.mark.parametrize("name", canonical_task_names())
def test_variant_iii_passes_the_statics_check_within_the_ranges(robot, name):
    solved = [s for s in iii_solutions("joint", name) if s.success]
    assert len(solved) >= 2, [s.status for s in iii_solutions("joint", name)]
    for sol in solved:
        data = json.loads(sol.to_json())
        assert data["model"] == "joint" and data["variant"] == "III"
        assert [s["joint_limits"] for s in sol.stages] == [False, True]
        assert statics_failures(data) == []
        for n, ls in sol.limbs.items():
            x1, x2 = ls.directions
            assert abs(ls.middle_axis @ x2) < 1e-9 and abs(ls.middle_axis @ x1) < 1e-9
            angles = root_and_middle_angles(sol.torso_frame, x1, ls.middle_axis, x2)
            assert range_violations(angles, robot.limbs[n]) == {}, (n, angles)


@pytest.mark.parametrize(
    "name",
    [
        *(n for n in canonical_task_names() if n != "stairs_walls"),
        pytest.param(
            "stairs_walls",
            marks=pytest.mark.xfail(
                strict=True,
                reason="two local optima (-0.4957, -0.4948); from the same stage-II posture, the vector model's "
                "stage I reaches the better one at seeds 1 and 2, the joint model's (angles clipped into the "
                "bounds) the other one (README, 'Joint-space model')",
            ),
        ),
    ],
)
def test_variant_iii_random_starts_reach_the_vector_models_best_objective(name):
    for model in ("joint", "vector"):  # both optima are equilibria, not merely equal to each other
        assert statics_failures(json.loads(best(model, name).to_json())) == [], model
    assert abs(best("joint", name).objective - best("vector", name).objective) < OBJECTIVE_TOL


@pytest.mark.parametrize("name", canonical_task_names())
def test_each_models_best_variant_iii_optimum_is_an_optimum_of_the_other(robot, name):
    """Same physics: started from the other model's best posture (posture and forces only, a cold start),
    each model's variant I stays at that objective."""
    task = canonical_task(name)
    for model, other in (("joint", "vector"), ("vector", "joint")):
        ref = best(other, name)
        cold = replace(ref, x=None, lam_g=None, lam_x=None, nlp_layout=None)
        sol = make_problem(robot, task, "I", model=model).solve(init=cold)
        assert sol.success and sol.start == "cold", sol.status
        assert statics_failures(json.loads(sol.to_json())) == [], model
        assert abs(sol.objective - ref.objective) < OBJECTIVE_TOL, (model, sol.objective, ref.objective)


def test_variant_iii_resolves_warm_from_its_solution_at_stage_i(robot):
    problem = JointPostureProblem(robot, canonical_task("quadruped_asym"), variant="III")
    sol = problem.solve(seed=0)
    again = problem.solve(init=sol)
    assert again.start == "warm" and [s["joint_limits"] for s in again.stages] == [True]
    assert again.iterations <= 5 and abs(again.objective - sol.objective) < 1e-8
    ii = JointPostureProblem(robot, canonical_task("quadruped_asym"), variant="II").solve(seed=0)
    from_ii = problem.solve(init=ii)  # a variant-II solution has axes, but starts variant III at stage II
    assert [s["joint_limits"] for s in from_ii.stages] == [False, True] and from_ii.success
    vector = PostureProblem(robot, canonical_task("quadruped_asym"), variant="III").solve(init=ii)
    assert [s["joint_limits"] for s in vector.stages] == [False, True] and vector.success


def test_make_problem_switches_models_by_name(robot):
    task = canonical_task("standing")
    joint = make_problem(robot, task, "III", model="joint")
    assert joint.model == "joint" and joint.solve(seed=0).model == "joint"
    assert JointPostureProblem(robot, task, "III").model == "joint"
    assert make_problem(robot, task, "III").model == "vector"
    with pytest.raises(MolEnvError, match="model must be one of"):
        make_problem(robot, task, model="joints")
