"""Joint ranges: variant III respects them, variant II is not bound by them; re-solves do not rebuild."""

from __future__ import annotations

import numpy as np
import pytest

from solvers import (
    PostureProblem,
    TaskStructureError,
    canonical_task,
    canonical_task_names,
    contact,
    problem_size,
)
from solvers.robots.kinematics import middle_axis, range_violations, root_and_middle_angles
from solvers.tasks.task import Task


@pytest.mark.parametrize("task", canonical_task_names())
def test_variant_III_respects_joint_ranges(robot, solutions, task):
    sol = solutions[(task, "III")]
    assert sol.success
    for n, limb in sol.limbs.items():
        x1, x2 = limb.directions
        angles = root_and_middle_angles(sol.torso_frame, x1, limb.middle_axis, x2)  # from the joint positions
        for joint, rng in robot.limbs[n].ranges.items():
            assert rng.lower - 1e-4 <= angles[joint] <= rng.upper + 1e-4, (n, joint, angles[joint])
        assert abs(limb.middle_axis @ x2) < 1e-5, "middle joint must be 1-DOF: x2 ⟂ axis"


def test_variant_II_ignores_joint_ranges(robot, solutions):
    """Over the six tasks, reconstructed variant-II angles leave the ranges somewhere (the paper's premise)."""
    outside = {}
    for task in canonical_task_names():
        sol = solutions[(task, "II")]
        for n, limb in sol.limbs.items():
            x1, x2 = limb.directions
            y1 = middle_axis(sol.torso_frame, x1, x2, robot.limbs[n])
            v = range_violations(root_and_middle_angles(sol.torso_frame, x1, y1, x2), robot.limbs[n])
            if v:
                outside[(task, n)] = v
    assert outside, "variant II happened to respect every range; the test tasks no longer exercise limits"


def test_range_violations_reports_out_of_range(robot):
    limb = robot.limbs["rleg"]
    assert range_violations({"root_pitch": 0.0, "root_roll": 0.0, "root_yaw": 0.0, "middle": 0.5}, limb) == {}
    bad = range_violations({"root_pitch": 0.0, "root_roll": 0.0, "root_yaw": 0.0, "middle": -0.3}, limb)
    assert bad == pytest.approx({"middle": 0.3})


def test_resolve_same_structure_does_not_rebuild(robot):
    problem = PostureProblem(robot, canonical_task("quadruped_sym"), variant="III")
    assert problem.n_builds == 2  # stage II and stage I
    first = problem.solve(seed=0)
    assert first.success
    base = canonical_task("quadruped_sym")
    for k, dx in enumerate((0.02, -0.03, 0.05)):
        moved = Task(
            "moved",
            {
                n: (
                    contact(lt.point + np.array([dx, 0.0, 0.0]), lt.frame[2], lt.frame[0], lt.friction, lt.contact_type)
                )
                for n, lt in base.limbs.items()
            },
        )
        sol = problem.solve(task=moved, init=first if k else "random", seed=k)
        assert sol.success, sol.status
        assert np.allclose(sol.limbs["rarm"].joints[2], moved.limbs["rarm"].point, atol=1e-6)
    assert problem.n_builds == 2


def test_other_structure_raises(robot):
    problem = PostureProblem(robot, canonical_task("standing"), variant="II")
    with pytest.raises(TaskStructureError, match="build a new PostureProblem"):
        problem.solve(task=canonical_task("quadruped_sym"))


def test_warm_start_from_solution_converges_fast(robot, solutions):
    problem = PostureProblem(robot, canonical_task("stairs_walls"), variant="II")
    cold = solutions[("stairs_walls", "II")]
    warm = problem.solve(init=cold)
    assert warm.success
    assert warm.objective == pytest.approx(cold.objective, abs=1e-6)
    assert warm.iterations < cold.iterations


def test_problem_size_matches_paper_structure(robot):
    """All-point quadruped: the paper's Table I counts plus e3 (3 variables, 3 constraints)."""
    base = canonical_task("quadruped_sym")
    points = Task("points", {n: contact(lt.point, contact_type="point") for n, lt in base.limbs.items()})
    size = problem_size(robot, points)
    assert size["II"] == {"N": 72, "M": 80}
    assert size["II w/o torques"] == {"N": 48, "M": 56}
    assert size["I"] == {"N": 96, "M": 132}
    assert size["I w/o torques"] == {"N": 72, "M": 108}


def test_torque_limits_bind_when_set_low(robot):
    """With 70 % of the unconstrained peak as limit, every joint keeps |t| <= limit and the bound is active."""
    from dataclasses import replace

    task = canonical_task("quadruped_sym")
    free = PostureProblem(robot, task, variant="II").solve(seed=0)
    peak = max(float(np.linalg.norm(t)) for limb in free.limbs.values() for t in limb.joint_torques)
    limit = 0.7 * peak
    weak = robot.with_changes(limbs={n: replace(lb, torque_limit=limit) for n, lb in robot.limbs.items()})
    sol = PostureProblem(weak, task, variant="II", torque_limits=True).solve(seed=0)
    assert sol.success, sol.status
    worst = max(float(np.linalg.norm(t)) for limb in sol.limbs.values() for t in limb.joint_torques)
    assert worst <= limit * (1 + 1e-5)
    assert worst == pytest.approx(limit, rel=1e-3), "the limit should be active"
