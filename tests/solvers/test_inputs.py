"""Bad input raises a typed error that says what is wrong; robot and task JSON round-trip."""

from __future__ import annotations

import copy
import json
import math
import warnings

import pytest

from solvers import (
    InvalidRobotError,
    InvalidSolutionError,
    InvalidTaskError,
    JointRange,
    MolEnvError,
    PostureProblem,
    RobotModel,
    Solution,
    Task,
    canonical_task,
    canonical_task_names,
    coman,
    contact,
    validate_task,
)
from solvers.jsonio import read_json


def _task_dict(**rleg_changes):
    d = canonical_task("standing").to_dict()
    d["limbs"]["rleg"].update(rleg_changes)
    return d


def _without(limb):
    d = canonical_task("standing").to_dict()
    del d["limbs"][limb]
    return d


def _without_mode(limb):
    d = canonical_task("standing").to_dict()
    del d["limbs"][limb]["mode"]
    return d


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (
            {
                "limbs": {
                    "tail": {"mode": "free"},
                    "lleg": {
                        "mode": "contact",
                        "target": [0, 0, 0],
                        "surface_frame": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
                        "friction": 0.5,
                    },
                }
            },
            "unknown limb",
        ),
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
        ({"default_mode": "free", "limbs": {"rleg": {"mode": "reach", "target": [0, 0, 0]}}}, "no contact at all"),
        ({"default_mode": "free", "limbs": {}}, "no contact at all"),
        ({"default_mode": "free", "limbs": {"rleg": {"mode": "contact", "target": [0, 0, 0]}}}, "surface_frame"),
        ({"default_mode": "free", "limbs": {"rleg": {"mode": "contact"}}}, "needs a target"),
        ({"default_mode": "free", "limbs": {"rleg": {"mode": "contact", "target": [0, 0]}}}, "3 numbers"),
        ([1, 2, 3], '"limbs"'),
        # a forgotten limb or mode is refused, not made free
        (_without("lleg"), "limb 'lleg' is missing from \"limbs\": give all four limbs"),
        (_without("larm"), 'or set "default_mode": "free"'),
        (_task_dict(mode=None) | {}, "limb 'rleg': mode None is not one of"),
        (_without_mode("rarm"), "limb 'rarm' has no \"mode\""),
        ({**canonical_task("standing").to_dict(), "default_mode": "reach"}, '"default_mode" may only be "free"'),
        # numbers are JSON numbers: no strings, no booleans
        (_task_dict(friction="0.8"), "limb 'rleg': friction must be a JSON number, got '0.8'"),
        (_task_dict(friction=True), "limb 'rleg': friction must be a JSON number, got True"),
        (_task_dict(target=[0.0, "0", 0.0]), r"limb 'rleg': target\[1\] must be a JSON number"),
        (_task_dict(target=[0.0, False, 0.0]), r"target\[1\] must be a JSON number, got False"),
        (_task_dict(target=[0.0, 10**400, 0.0]), "too large to be a number"),
        (_task_dict(surface_frame=[[1, 0, 0], [0, 1, 0], [0, 0, "1"]]), r"surface_frame\[2\]\[2\] must be a JSON"),
        (_task_dict(surface_frame=[[1, 0, 0], [0, 1, 0], [0, 0, True]]), r"surface_frame\[2\]\[2\] must be a JSON"),
        (_task_dict(surface_frame="up"), "surface_frame must be 3 rows of 3 numbers"),
        (_task_dict(target={"x": 0}), "target must be a list of 3 numbers"),
        # bounds
        (_task_dict(friction=1e308), r"friction must be a number in \(0, 10\]"),
        (_task_dict(friction=10.5), r"friction must be a number in \(0, 10\]"),
        (_task_dict(friction=math.nan), r"friction must be a number in \(0, 10\]"),
        (_task_dict(target=[1e308, 0.0, 0.0]), "out of range: every coordinate must lie within ±1000 m"),
        (_task_dict(surface_frame=[[1e308, 0, 0], [0, 1, 0], [0, 0, 1]]), "unit vectors"),
        # other fields
        (_task_dict(contact_type=["patch"]), "contact_type must be 'point' or 'patch'"),
        ({**canonical_task("standing").to_dict(), "name": 7}, '"name" must be a JSON string'),
        ({**canonical_task("standing").to_dict(), "description": None}, '"description" must be a JSON string'),
        (_task_dict(friction=None), "limb 'rleg': a contact needs \"friction\""),
        ({**canonical_task("standing").to_dict(), "schema": "mol_env.solution/1"}, 'not "mol_env.task/1"'),
        ({"limbs": {**canonical_task("standing").to_dict()["limbs"], "rleg": "free"}}, "expected an object"),
    ],
)
def test_bad_task_raises_typed_error(data, message):
    with pytest.raises(InvalidTaskError, match=message) as info:
        Task.from_dict(data)
    assert "\n" not in str(info.value)


def test_huge_numbers_give_no_numpy_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for d, message in (
            (_task_dict(target=[1e308, 0.0, 0.0]), "target .* is out of range: every coordinate must lie within"),
            (_task_dict(surface_frame=[[1e308, 0, 0], [0, 1, 0], [0, 0, 1]]), "surface_frame rows must be unit"),
        ):
            with pytest.raises(InvalidTaskError, match=message):
                Task.from_dict(d)


def test_python_api_still_defaults_missing_limbs_to_free():
    """`Task(name, limbs)` is an explicit API (canonical tasks, tests): limbs left out are free there."""
    task = Task("one foot", {"lleg": contact((0, 0.07, 0), contact_type="patch")})
    assert task.limbs["rleg"].mode == "free" and task.limbs["larm"].mode == "free"
    with pytest.raises(InvalidTaskError, match="friction must be a number in"):
        Task("slippery", {"lleg": contact((0, 0.07, 0), friction=50.0, contact_type="patch")})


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


def test_default_mode_free_makes_missing_limbs_free_and_contact_type_defaults_by_limb():
    task = Task.from_dict(
        {
            "default_mode": "free",
            "limbs": {
                "lleg": {
                    "mode": "contact",
                    "target": [0, 0, 0],
                    "surface_frame": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
                    "friction": 0.5,
                }
            },
        }
    )
    assert task.limbs["rleg"].mode == "free" and task.limbs["larm"].mode == "free"
    assert task.limbs["lleg"].contact_type == "patch"
    assert "default_mode" not in task.extra and "default_mode" not in task.to_dict()
    assert Task.from_dict(task.to_dict()) == task, "to_dict writes all four limbs"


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


# -- solution files: one structural check (Solution.from_dict), shared by `plot` and `verify` -------------------


@pytest.fixture(scope="module")
def solution_dict():
    sol = PostureProblem(coman(), canonical_task("standing"), variant="II").solve(seed=0)
    assert sol.success
    return json.loads(sol.to_json())


def _set(*path_and_value):
    *path, value = path_and_value

    def change(d):
        for key in path[:-1]:
            d = d[key]
        d[path[-1]] = value

    return change


def _drop(*path):
    def change(d):
        for key in path[:-1]:
            d = d[key]
        del d[path[-1]]

    return change


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (_drop("limbs", "larm"), "limb 'larm' is missing from 'limbs': a solution has all four limbs"),
        (_set("limbs", "tail", {}), r"unknown limb\(s\) \['tail'\]"),
        (_drop("limbs", "rleg", "joints"), "limbs.rleg.joints is missing"),
        (_drop("limbs", "rleg", "force"), "limbs.rleg.force is missing"),
        (_drop("limbs", "rleg", "mode"), "limbs.rleg.mode is missing"),
        (_drop("limbs", "rleg", "target"), "limbs.rleg.target is missing"),
        (_drop("limbs", "rleg", "surface_frame"), "limbs.rleg.surface_frame is missing"),
        (_set("limbs", "rleg", "friction", None), "limbs.rleg.friction must be a number > 0 for a contact"),
        (_set("limbs", "rleg", "mode", "hover"), "limbs.rleg.mode 'hover' is not one of"),
        (_set("limbs", "rleg", "contact_type", "suction"), "limbs.rleg.contact_type 'suction' is not"),
        (_set("limbs", "rleg", "force", [math.nan, 0.0, 0.0]), r"limbs.rleg.force\[0\] is not finite \(got nan\)"),
        (_set("limbs", "rleg", "force", [0.0, 0.0, math.inf]), r"limbs.rleg.force\[2\] is not finite"),
        (_set("limbs", "rleg", "force", [0.0, 0.0, 1e308]), r"limbs.rleg.force\[2\] = 1e\+308 is out of range"),
        (_set("limbs", "rleg", "force", [0.0, 0.0, "1"]), r"limbs.rleg.force\[2\] must be a JSON number, got '1'"),
        (_set("limbs", "rleg", "force", [0.0, 0.0, True]), r"limbs.rleg.force\[2\] must be a JSON number, got True"),
        (_set("limbs", "rleg", "force", [0.0, 0.0]), "limbs.rleg.force must be a list of 3 numbers"),
        (_set("limbs", "rleg", "joints", [[0.0] * 3] * 2), "limbs.rleg.joints must be 3 rows of 3 numbers"),
        (_set("limbs", "rleg", "friction", "0.8"), "limbs.rleg.friction must be a JSON number, got '0.8'"),
        (_set("limbs", "rleg", "patch_half_width", False), "limbs.rleg.patch_half_width must be a JSON number"),
        (_set("limbs", "rleg", "segments", [{}, {}]), r"limbs.rleg.segments\[0\].length is missing"),
        (_set("limbs", "rleg", "segments", "two"), "limbs.rleg.segments must be a list of two objects"),
        (lambda d: d["limbs"]["rleg"]["segments"][1].__setitem__("mass", 0.0), r"segments\[1\].mass must be > 0"),
        (_set("limbs", "lleg", "joint_angles", {"middle": "0.1"}), "limbs.lleg.joint_angles.middle must be a JSON"),
        (_set("limbs", "rleg", []), "limbs.rleg must be an object"),
        (_set("limbs", []), "'limbs' must be an object"),
        (_drop("gravity"), "field 'gravity' is missing"),
        (_set("gravity", [0, 0, 0]), "'gravity' is zero"),
        (_set("success", "true"), "'success' must be true or false"),
        (_set("iterations", 53.0), "iterations must be a JSON integer"),
        (_set("iterations", -1), "'iterations' must be >= 0"),
        (_set("objective", "-0.45"), "objective must be a JSON number"),
        (_set("status", 0), "status must be a JSON string"),
        (_set("torso", {"mass": True, "com": [0, 0, 0]}), "torso.mass must be a JSON number, got True"),
        (_set("torso", "heavy"), "'torso' must be an object"),
        (_set("weights", [1, 0]), "weights must be an object"),
        (_set("residuals", {"static": "0"}), "residuals.static must be a JSON number"),
        (_set("stages", {}), "stages must be a list of objects"),
        (_set("schema", "mol_env.task/1"), "schema 'mol_env.task/1' is not 'mol_env.solution/1'"),
    ],
)
def test_bad_solution_raises_typed_error(solution_dict, change, message):
    d = copy.deepcopy(solution_dict)
    change(d)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InvalidSolutionError, match=message) as info:
            Solution.from_dict(d)
    assert "\n" not in str(info.value)


def test_free_limb_of_a_solution_needs_no_target(solution_dict):
    d = copy.deepcopy(solution_dict)
    assert d["limbs"]["rarm"]["mode"] == "free" and d["limbs"]["rarm"]["target"] is None
    assert Solution.from_dict(d).limbs["rarm"].target is None


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (bytes(range(256)), r"is not UTF-8 text \(byte 0x80 at offset 128\)"),
        (b"[1, 2", "is not valid JSON"),
        (b"[" * 100_000, "nested too deeply"),
        (b"1" * 5000, "an integer has too many digits"),
    ],
)
def test_unreadable_files_raise_typed_errors(tmp_path, content, message):
    path = tmp_path / "f.json"
    path.write_bytes(content)
    with pytest.raises(InvalidSolutionError, match=message):
        Solution.from_json(path)
    with pytest.raises(InvalidTaskError, match=message):
        read_json(path, "task file", InvalidTaskError)


def test_utf8_bom_is_accepted(tmp_path):
    path = tmp_path / "t.json"
    path.write_bytes(b"\xef\xbb\xbf" + json.dumps(canonical_task("standing").to_dict()).encode())
    assert Task.from_dict(read_json(path, "task file", InvalidTaskError)) == canonical_task("standing")
