"""Per-joint torque limits (`torque_limits="joints"`, solvers.nlp.joint_torques): each joint's constraint row
is violated exactly when that joint's torque exceeds its effort, a solve holds every joint within its effort
(the one lowered below the unlimited optimum's torque becomes active), and the efforts' place in the model
leaves coman()'s JSON and fingerprint as they were. The torques themselves are checked against pinocchio on the
generated URDF in tests/eval/test_joint_torques_urdf.py."""

from __future__ import annotations

import dataclasses
import json

import casadi as ca
import numpy as np
import pytest

from solvers import PostureProblem, canonical_task, coman
from solvers.errors import InvalidRobotError, MolEnvError
from solvers.nlp.base import parameter_vector
from solvers.nlp.joint_torques import joint_torques
from solvers.robots.kinematics import solution_middle_axis
from solvers.robots.model import JOINT_KEYS, LIMB_NAMES, RobotModel, robot_fingerprint
from solvers.vector.initial import vector_from_solution
from solvers.vector.nlp import build_posture_nlp

YAW_ROLL_PITCH = ("yaw", "roll", "pitch")


def with_efforts(robot: RobotModel, efforts: dict[str, tuple[float, float, float, float]]) -> RobotModel:
    limbs = {n: dataclasses.replace(limb, joint_efforts=efforts.get(n)) for n, limb in robot.limbs.items()}
    return robot.with_changes(limbs=limbs)


def ordered(order: tuple[str, str, str]) -> RobotModel:
    """coman() with every root in `order` (its ranges fit yaw-roll-pitch: the middle angle, roll, within ±π/2)."""
    base = coman()
    return base.with_changes(limbs={n: dataclasses.replace(lb, root_order=order) for n, lb in base.limbs.items()})


def torques(robot: RobotModel, sol) -> dict[str, dict[str, float]]:
    """{limb: {joint: τ [N·m]}} of a solution, from its segment vectors and joint moments."""
    out = {}
    for n in LIMB_NAMES:
        ls = sol.limbs[n]
        x1, x2 = ls.directions
        y1 = solution_middle_axis(sol.torso_frame, x1, x2, robot.limbs[n], ls.middle_axis)
        out[n] = joint_torques(robot.limbs[n], tuple(sol.torso_frame), x1, y1, *ls.joint_torques)
    return out


def violated_rows(robot: RobotModel, task, sol) -> set[str]:
    """The `.torque_*` rows of the vector NLP with per-joint limits that `sol` violates (by more than 1e-9)."""
    nlp = build_posture_nlp(robot, task, joint_limits=False, torque_limits="joints")
    g = np.asarray(
        ca.Function("g", [nlp.w, nlp.p], [nlp.g])(vector_from_solution(nlp, robot, sol), parameter_vector(nlp, task))
    ).ravel()
    bad = (g < nlp.lbg - 1e-9) | (g > nlp.ubg + 1e-9)
    return {name for name, sl in nlp.constraints.blocks.items() if ".torque_" in name and bad[sl].any()}


@pytest.fixture(
    scope="module", params=[("pitch", "roll", "yaw"), YAW_ROLL_PITCH], ids=["pitch-roll-yaw", "yaw-roll-pitch"]
)
def solved(request):
    robot = ordered(request.param)
    task = canonical_task("quadruped_asym")
    sol = PostureProblem(robot, task, variant="III").solve(seed=0)
    assert sol.success
    return robot, task, sol


@pytest.mark.parametrize("limb", ["rleg", "larm"])
def test_one_joint_over_its_effort_violates_exactly_its_row(solved, limb):
    robot, task, sol = solved
    tau = torques(robot, sol)
    roomy = {n: tuple(3.0 * abs(tau[n][k]) + 1.0 for k in JOINT_KEYS) for n in LIMB_NAMES}
    assert violated_rows(with_efforts(robot, roomy), task, sol) == set()
    for i, key in enumerate(JOINT_KEYS):
        assert abs(tau[limb][key]) > 0.05, key  # a loaded joint
        efforts = dict(roomy)
        efforts[limb] = tuple(0.8 * abs(tau[limb][key]) if j == i else e for j, e in enumerate(roomy[limb]))
        row = f"{limb}.torque_{key.removeprefix('root_')}"
        assert violated_rows(with_efforts(robot, efforts), task, sol) == {row}
        efforts[limb] = tuple(1.2 * abs(tau[limb][key]) if j == i else e for j, e in enumerate(roomy[limb]))
        assert violated_rows(with_efforts(robot, efforts), task, sol) == set()


@pytest.mark.parametrize("model", ["vector", "joint"])
@pytest.mark.parametrize("key", ["root_pitch", "root_roll"])
def test_a_solve_holds_each_joint_within_its_effort(key, model):
    robot = ordered(YAW_ROLL_PITCH)
    task = canonical_task("single_support")
    free = PostureProblem(robot, task, variant="III").solve(seed=1)
    before = abs(torques(robot, free)["lleg"][key])  # the stance leg
    efforts = {n: robot.limbs[n].joint_efforts or (40.0,) * 4 for n in LIMB_NAMES}
    efforts["lleg"] = tuple(0.7 * before if k == key else 40.0 for k in JOINT_KEYS)
    limited = with_efforts(robot, efforts)
    sol = PostureProblem(limited, task, variant="III", model=model, torque_limits="joints").solve(seed=1)
    assert sol.success
    tau = torques(limited, sol)
    for n in LIMB_NAMES:
        for k in JOINT_KEYS:
            assert abs(tau[n][k]) <= limited.limbs[n].joint_effort(k) * (1 + 1e-6), (n, k)
    assert abs(tau["lleg"][key]) == pytest.approx(0.7 * before, rel=1e-4)  # active


def test_without_efforts_every_joint_takes_the_limb_limit():
    robot = coman()
    assert [robot.limbs["rarm"].joint_effort(k) for k in JOINT_KEYS] == [40.0] * 4
    task = canonical_task("quadruped_asym")
    nlp = build_posture_nlp(robot, task, joint_limits=True, torque_limits="joints")
    assert {f"rarm.torque_{k.removeprefix('root_')}" for k in JOINT_KEYS} <= set(nlp.constraints.blocks)


def test_efforts_leave_comans_json_and_fingerprint_alone():
    robot = coman()
    assert "joint_efforts" not in json.dumps(robot.to_dict())
    assert RobotModel.from_dict(robot.to_dict()) == robot
    limited = with_efforts(robot, {"rleg": (50.0, 60.0, 70.0, 80.0)})
    data = limited.to_dict()
    assert data["limbs"]["rleg"]["joint_efforts"] == [50.0, 60.0, 70.0, 80.0]
    assert "joint_efforts" not in data["limbs"]["lleg"]
    assert RobotModel.from_dict(data) == limited
    assert limited.limbs["rleg"].joint_effort("root_yaw") == 70.0
    assert robot_fingerprint(limited) != robot_fingerprint(robot)
    with pytest.raises(InvalidRobotError, match="joint_efforts"):
        with_efforts(robot, {"rleg": (50.0, 0.0, 70.0, 80.0)})


def test_the_option_is_checked():
    with pytest.raises(MolEnvError, match="torque_limits"):
        PostureProblem(coman(), canonical_task("standing"), torque_limits="joint")  # type: ignore[arg-type]


def test_inactive_limits_leave_variant_three_where_it_was():
    """Stage II of variant III stays the unlimited one; limits that do not bind reach the same optimum."""
    robot = with_efforts(coman(), {n: (1000.0,) * 4 for n in LIMB_NAMES})
    task = canonical_task("quadruped_asym")
    off = PostureProblem(robot, task, variant="III").solve(seed=0)
    joints = PostureProblem(robot, task, variant="III", torque_limits="joints").solve(seed=0)
    assert off.success and joints.success
    assert joints.stages[0]["iterations"] == off.stages[0]["iterations"]
    assert joints.objective == pytest.approx(off.objective, abs=1e-7)
    assert np.allclose(joints.limbs["rarm"].joints, off.limbs["rarm"].joints, atol=1e-6)


def test_batch_jobs_take_the_option():
    from solvers.batch import solve_many
    from solvers.batch.jobs import check_jobs, random_start_jobs
    from solvers.errors import InvalidJobError

    task = canonical_task("single_support")
    jobs = random_start_jobs([task], 1, "III", torque_limits="joints")
    check_jobs(jobs)  # the layouts of both stages (stage II without the per-joint rows)
    (result,) = solve_many(jobs, workers=1, progress=False)
    direct = PostureProblem(coman(), task, variant="III", torque_limits="joints").solve(seed=0)
    assert result["success"] and result["objective"] == direct.objective
    with pytest.raises(InvalidJobError, match="torque_limits"):
        check_jobs(random_start_jobs([task], 1, "III", torque_limits="joint"))


def test_an_effort_scale_without_joint_efforts_is_refused():
    from solvers.errors import InvalidRobotError
    from solvers.robots import load_robot

    with pytest.raises(InvalidRobotError, match="joint_efforts=True"):
        load_robot("coman", effort_scale=0.9)
