"""Bad input raises a typed error that says what is wrong; robot and task JSON round-trip."""

from __future__ import annotations

import json
import math

import pytest

from solvers import (
    InvalidRobotError,
    InvalidTaskError,
    JointRange,
    MolEnvError,
    PostureProblem,
    RobotModel,
    Task,
    canonical_task,
    canonical_task_names,
    coman,
    validate_task,
)


def _task_dict(**rleg_changes):
    d = canonical_task("standing").to_dict()
    d["limbs"]["rleg"].update(rleg_changes)
    return d


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"limbs": {"tail": {"mode": "free"}, "lleg": {"mode": "contact", "target": [0, 0, 0],
                                                        "surface_frame": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
                                                        "friction": 0.5}}}, "unknown limb"),
        (_task_dict(target=[0.0, math.nan, 0.0]), "NaN or inf"),
        (_task_dict(target=[0.0, math.inf, 0.0]), "NaN or inf"),
        (_task_dict(surface_frame=[[1, 0, 0], [0, 2, 0], [0, 0, 1]]), "unit vectors"),
        (_task_dict(surface_frame=[[1, 0, 0], [0.6, 0.8, 0], [0, 0, 1]]), "orthogonal"),
        (_task_dict(surface_frame=[[1, 0, 0], [0, -1, 0], [0, 0, 1]]), "right-handed"),
        (_task_dict(surface_frame=[[1, 0, 0], [0, math.nan, 0], [0, 0, 1]]), "NaN or inf"),
        (_task_dict(friction=0.0), "friction must be"),
        (_task_dict(friction=-0.3), "friction must be"),
        (_task_dict(mode="hover"), "mode 'hover'"),
        (_task_dict(contact_type="suction"), "contact_type"),
        ({"limbs": {"rleg": {"mode": "reach", "target": [0, 0, 0]}}}, "no contact at all"),
        ({"limbs": {}}, "no contact at all"),
        ({"limbs": {"rleg": {"mode": "contact", "target": [0, 0, 0]}}}, "surface_frame"),
        ({"limbs": {"rleg": {"mode": "contact"}}}, "needs a target"),
        ({"limbs": {"rleg": {"mode": "contact", "target": [0, 0]}}}, "3 numbers"),
        ([1, 2, 3], '"limbs"'),
    ],
)
def test_bad_task_raises_typed_error(data, message):
    with pytest.raises(InvalidTaskError, match=message):
        Task.from_dict(data)


def test_unreachable_targets_are_rejected_before_solving(robot):
    d = canonical_task("standing").to_dict()
    d["limbs"]["lleg"]["target"] = [2.5, 0.1, 0.0]
    task = Task.from_dict(d)
    with pytest.raises(InvalidTaskError, match="apart but the robot spans at most") as info:
        PostureProblem(robot, task)
    assert info.value.limb == "lleg"


def test_patch_contact_on_a_hand_is_rejected(robot):
    d = canonical_task("quadruped_sym").to_dict()
    d["limbs"]["rarm"]["contact_type"] = "patch"
    with pytest.raises(InvalidTaskError, match="needs a sole"):
        validate_task(Task.from_dict(d), robot)


def test_errors_share_one_root():
    assert issubclass(InvalidTaskError, MolEnvError) and issubclass(InvalidRobotError, MolEnvError)


@pytest.mark.parametrize("name", canonical_task_names())
def test_task_json_round_trip(name):
    task = canonical_task(name)
    again = Task.from_dict(json.loads(json.dumps(task.to_dict())))
    assert again == task
    assert again.structure == task.structure


def test_missing_limbs_are_free_and_contact_type_defaults_by_limb():
    task = Task.from_dict({"limbs": {"lleg": {"mode": "contact", "target": [0, 0, 0],
                                              "surface_frame": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "friction": 0.5}}})
    assert task.limbs["rleg"].mode == "free" and task.limbs["larm"].mode == "free"
    assert task.limbs["lleg"].contact_type == "patch"


def test_task_json_ignores_extra_keys():
    d = canonical_task("standing").to_dict()
    d["comment"] = "from a user"
    d["limbs"]["rleg"]["colour"] = "red"
    assert Task.from_dict(d).limbs == canonical_task("standing").limbs


def test_robot_json_round_trip():
    r = coman()
    again = RobotModel.from_dict(json.loads(json.dumps(r.to_dict())))
    assert again == r
    assert again.total_mass == pytest.approx(30.0)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d["limbs"]["rleg"]["upper"].__setitem__("mass", -1.0), "must be > 0"),
        (lambda d: d["limbs"]["rleg"].__setitem__("middle", {"lower": 0.0, "upper": 3.5}), "below pi"),
        (lambda d: d["limbs"]["rleg"].__setitem__("middle", {"lower": 1.0, "upper": 0.5}), "must be below"),
        (lambda d: d["limbs"].pop("larm"), "exactly the limbs"),
        (lambda d: d["torso"].pop("mass"), "missing"),
    ],
)
def test_bad_robot_raises_typed_error(change, message):
    d = coman().to_dict()
    change(d)
    with pytest.raises(InvalidRobotError, match=message):
        RobotModel.from_dict(d)


def test_joint_range_contains():
    assert JointRange(0.0, 1.0).contains(0.5) and not JointRange(0.0, 1.0).contains(1.1)
