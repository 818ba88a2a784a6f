"""Solutions are static equilibria, checked from their JSON alone by tests/solvers/statics_check.py."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from solvers import Solution, canonical_task_names
from tests.solvers.statics_check import statics_failures

CASES = [(n, v) for n in canonical_task_names() for v in ("II", "III")]


@pytest.mark.parametrize(("task", "variant"), CASES)
def test_solution_is_static_equilibrium(solutions, task, variant):
    sol = solutions[(task, variant)]
    assert sol.success, sol.status
    data = json.loads(sol.to_json())
    assert statics_failures(data) == []


@pytest.mark.parametrize(
    ("tamper", "expected"),
    [
        (
            lambda d: d["limbs"]["rleg"].__setitem__("force", (np.asarray(d["limbs"]["rleg"]["force"]) * 1.2).tolist()),
            "net force",
        ),
        (
            lambda d: d["torso"].__setitem__(
                "com", (np.asarray(d["torso"]["com"]) + np.array([0.05, 0.0, 0.0])).tolist()
            ),
            "com differs",
        ),
        (
            lambda d: d["limbs"]["lleg"]["joints"][1].__setitem__(0, d["limbs"]["lleg"]["joints"][1][0] + 0.01),
            "length is off",
        ),
        (
            lambda d: d["limbs"]["rleg"]["joint_torques"][0].__setitem__(
                0, d["limbs"]["rleg"]["joint_torques"][0][0] + 2.0
            ),
            "joint torque 0",
        ),
        (
            lambda d: d["limbs"]["rleg"].__setitem__(
                "force",
                (
                    np.asarray(d["limbs"]["rleg"]["force"])
                    + 0.8 * np.asarray(d["limbs"]["rleg"]["force"])[2] * np.array([1.0, 0, 0])
                ).tolist(),
            ),
            "friction pyramid",
        ),
    ],
)
def test_statics_check_catches_tampering(solutions, tamper, expected):
    data = json.loads(solutions[("standing", "III")].to_json())
    bad = copy.deepcopy(data)
    tamper(bad)
    failures = statics_failures(bad)
    assert any(expected in f for f in failures), failures


def test_cop_check_catches_pressure_outside_sole(solutions):
    data = json.loads(solutions[("single_support", "II")].to_json())
    leg = data["limbs"]["lleg"]
    fn = np.asarray(leg["force"]) @ np.asarray(leg["surface_frame"][2])
    leg["contact_torque"] = (np.asarray(leg["surface_frame"][0]) * leg["patch_half_width"] * fn).tolist()
    assert any("centre of pressure" in f for f in statics_failures(data))


def test_solution_json_round_trip(solutions):
    sol = solutions[("stairs_walls", "III")]
    again = Solution.from_json(sol.to_json())
    assert json.loads(again.to_json()) == json.loads(sol.to_json())


def test_solution_file_round_trip(tmp_path, solutions):
    sol = solutions[("pick_object", "II")]
    path = tmp_path / "sol.json"
    sol.to_json(path)
    assert Solution.from_json(path).to_dict() == json.loads(path.read_text())
    assert [p.name for p in tmp_path.iterdir()] == ["sol.json"], "temporary file left behind"


@pytest.mark.parametrize("tilt_deg", [10.0, 20.0])
@pytest.mark.parametrize("variant", ["II", "III"])
def test_single_patch_on_a_tilted_surface_balances_every_moment(robot, tilt_deg, variant):
    """One foot on a ramp: the vertical moment is a real constraint there (it is 0 = 0 only on flat ground)."""
    from solvers import PostureProblem, Task, contact

    a = np.radians(tilt_deg)
    task = Task(
        "ramp",
        {"lleg": contact((0.0, 0.073, 0.0), normal=(np.sin(a), 0.0, np.cos(a)), friction=0.8, contact_type="patch")},
    )
    sol = PostureProblem(robot, task, variant=variant).solve(seed=1)
    assert sol.success, sol.status
    assert statics_failures(json.loads(sol.to_json())) == []


def test_statics_check_catches_twist_beyond_the_bound(solutions):
    data = json.loads(solutions[("standing", "III")].to_json())
    leg = data["limbs"]["rleg"]
    nz = np.asarray(leg["surface_frame"][2])
    fn = np.asarray(leg["force"]) @ nz
    leg["contact_torque"] = (np.asarray(leg["contact_torque"]) + 2 * leg["torsion_limit"] * fn * nz).tolist()
    assert any("twisting moment" in f for f in statics_failures(data))
