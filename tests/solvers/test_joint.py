"""The joint-space model (variant II): conventions, the shared optimum with the vector model, statics."""

from __future__ import annotations

import json

import numpy as np
import pytest

from solvers import MolEnvError, PostureProblem, Solution, canonical_task, canonical_task_names
from solvers.joint.coordinates import N_Q, coordinates_from_vectors, limb_vectors, torso_rotation
from solvers.joint.initial import random_joint_guess
from solvers.joint.problem import JointPostureProblem
from solvers.kinematics import root_and_middle_angles
from solvers.robot import LIMB_NAMES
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


def test_only_variant_ii_is_built(robot):
    with pytest.raises(MolEnvError, match="variant 'II' only"):
        JointPostureProblem(robot, canonical_task("standing"), variant="III")
