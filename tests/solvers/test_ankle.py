"""A foot with an ankle height (`Limb.sole_height`): the lower segment ends at the ankle, which a flat sole (a
patch contact) puts at the contact point plus that height along the surface normal, the contact wrench acting at
the sole (`solvers.nlp.statics_terms.add_limb_terms`, both formulations; `solvers.assembly`). Checked on solved
postures of coman() given a 5 cm ankle, with the independent statics check of tests/solvers/statics_check.py."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from solvers import PostureProblem, Solution, canonical_task, coman, make_problem
from solvers.errors import InvalidRobotError
from solvers.robots.model import RobotModel, robot_fingerprint
from solvers.tasks.task import Task, contact
from tests.solvers.statics_check import statics_failures

SOLE = 0.05  # [m] the ankle height given to coman()'s feet, taken from its shank (its reach is unchanged)


def with_ankles(robot: RobotModel, height: float = SOLE) -> RobotModel:
    limbs = dict(robot.limbs)
    for n in ("rleg", "lleg"):
        leg = limbs[n]
        lower = dataclasses.replace(leg.lower, length=leg.lower.length - height)
        limbs[n] = dataclasses.replace(leg, lower=lower, sole_height=height)
    return robot.with_changes(limbs=limbs)


def slope_task() -> Task:
    """Standing with the left foot on a 15° slope (its normal tilted forward and inward)."""
    base = canonical_task("standing")
    normal = np.array([np.sin(0.26), -0.1, np.cos(0.26)])
    lleg = contact(base.limbs["lleg"].point + np.array([0.0, 0.0, 0.02]), normal, contact_type="patch")
    return Task("slope", {**base.limbs, "lleg": lleg})


def x2_of(sol: Solution) -> np.ndarray:
    ls = sol.limbs["lleg"]
    return (ls.ankle - ls.joints[1]) / np.linalg.norm(ls.ankle - ls.joints[1])


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    return with_ankles(coman())


@pytest.fixture(scope="module")
def solved(robot):
    tasks = {"standing": canonical_task("standing"), "single_support": canonical_task("single_support")}
    tasks["slope"] = slope_task()
    out = {}
    for name, task in tasks.items():
        for model in ("vector", "joint"):
            out[(name, model)] = make_problem(robot, task, "III", model=model).solve(seed=0)
    return out


@pytest.mark.parametrize("model", ["vector", "joint"])
@pytest.mark.parametrize("name", ["standing", "single_support", "slope"])
def test_a_flat_soles_ankle_sits_its_height_above_the_contact_along_the_normal(solved, robot, name, model):
    sol = solved[(name, model)]
    assert sol.success, sol.status
    for n in ("rleg", "lleg"):
        ls = sol.limbs[n]
        assert ls.ankle is not None
        assert np.linalg.norm(ls.ankle - ls.joints[1]) == pytest.approx(robot.limbs[n].lower.length, abs=1e-6)
        if ls.mode == "contact":
            assert ls.joints[2] == pytest.approx(ls.target, abs=1e-6)  # the sole on its target
            assert ls.ankle - ls.joints[2] == pytest.approx(SOLE * ls.surface_frame[2], abs=1e-6)
        else:  # a free foot: the sole hangs along the lower segment
            x2 = (ls.ankle - ls.joints[1]) / robot.limbs[n].lower.length
            assert ls.joints[2] - ls.ankle == pytest.approx(SOLE * x2, abs=1e-6)
    assert statics_failures(json.loads(sol.to_json())) == []  # the wrench at the sole in the joint torques
    again = Solution.from_json(sol.to_json()).limbs["lleg"]
    assert np.array_equal(again.ankle, sol.limbs["lleg"].ankle) and np.array_equal(again.directions[1], x2_of(sol))


@pytest.mark.parametrize("name", ["standing", "single_support", "slope"])
def test_both_formulations_reach_one_optimum_with_ankles(solved, name):
    vector, joint = solved[(name, "vector")], solved[(name, "joint")]
    assert vector.objective == pytest.approx(joint.objective, abs=1e-5)


def test_the_knee_torque_carries_the_soles_moment_arm(solved, robot):
    """On the slope the contact force is not along the normal: the knee's moment about the sole and about the
    ankle differ by (ankle - sole) × F, which the solved torque must include."""
    sol = solved[("slope", "vector")]
    ls = sol.limbs["lleg"]
    g = sol.gravity * robot.limbs["lleg"].lower.mass
    knee = ls.joints[1]

    def knee_torque(point: np.ndarray) -> np.ndarray:  # parent on child: -(moment of the distal loads)
        return -(np.cross(ls.segments[1]["com"] - knee, g) + np.cross(point - knee, ls.force) + ls.contact_torque)

    at_sole, at_ankle = knee_torque(ls.joints[2]), knee_torque(ls.ankle)
    assert ls.joint_torques[1] == pytest.approx(at_sole, abs=1e-6 * robot.weight)
    assert np.linalg.norm(at_sole - at_ankle) > 0.5  # [N·m] the test can tell the two apart


def test_statics_check_refuses_an_ankle_off_the_normal(solved):
    data = json.loads(solved[("standing", "vector")].to_json())
    data["limbs"]["lleg"]["ankle"][0] += 0.01
    failures = statics_failures(data)
    assert "lleg: ankle not above its sole along the surface normal" in failures


def test_coman_has_no_ankle_height_and_its_json_and_fingerprint_are_unchanged(robot):
    plain = coman()
    assert all(limb.sole_height == 0.0 for limb in plain.limbs.values())
    assert all("sole_height" not in limb for limb in plain.to_dict()["limbs"].values())
    assert "ankle" not in PostureProblem(plain, canonical_task("standing")).solve(seed=0).to_dict()["limbs"]["lleg"]
    again = RobotModel.from_dict(robot.to_dict())
    assert again.limbs["lleg"].sole_height == SOLE and robot_fingerprint(again) == robot_fingerprint(robot)
    assert robot_fingerprint(robot) != robot_fingerprint(plain)
    assert robot.limbs["lleg"].reach == pytest.approx(plain.limbs["lleg"].reach, abs=1e-15)


def test_an_ankle_height_is_a_foots_and_not_negative():
    arm = dataclasses.replace(coman().limbs["rarm"], sole_height=0.02)
    with pytest.raises(InvalidRobotError, match="hand has none"):
        coman().with_changes(limbs={**coman().limbs, "rarm": arm})
    with pytest.raises(InvalidRobotError, match="sole_height must be >= 0"):
        with_ankles(coman(), -0.01)
