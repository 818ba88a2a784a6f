"""`mol-env robot --robot NAME|PATH` / `--urdf PATH`: the lumped model, its fidelity table and the file's defects."""

from __future__ import annotations

import json

import pytest

from tests.eval.cli_run import assert_one_line_error, run_cli
from tests.solvers.robots.synthetic import Options, humanoid_urdf

pytest.importorskip("pinocchio")


def test_robot_g1_json_has_the_model_and_the_fidelity_table():
    out = run_cli("robot", "--robot", "g1", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["schema"] == "mol_env.urdf_robot/1" and data["model"]["name"] == "g1"
    segments = [row["segment"] for row in data["fidelity"]]
    assert segments[:2] == ["rleg.upper", "rleg.lower"] and segments[-1] == "torso"
    assert data["limbs"]["lleg"]["root_axes"] == ["pitch", "roll", "yaw"]
    assert {d["kind"] for d in data["defects"]} == {"missing_inertial"}


def test_robot_urdf_table(tmp_path):
    path = tmp_path / "robot.urdf"
    path.write_text(humanoid_urdf(Options(zero_mass="head")))
    out = run_cli("robot", "--urdf", str(path))
    assert out.returncode == 0, out.stderr
    assert "fidelity" in out.stdout and "lleg.upper" in out.stdout and "zero_mass: head" in out.stdout


def test_robot_table_shows_the_nlp_root_order():
    out = run_cli("robot", "--robot", "talos")
    assert out.returncode == 0, out.stderr
    rows = {line.split()[0]: line.split()[1:3] for line in out.stdout.splitlines() if line[:4] in ("rleg", "rarm")}
    assert rows["rleg"] == ["yaw-roll-pitch", "yaw-roll-pitch"]  # the URDF's axes, the NLP's order
    assert rows["rarm"] == ["yaw-roll-yaw", "yaw-roll-yaw"]  # a proper Euler order, no bounding box


def test_robot_that_does_not_fit_exits_2_naming_its_joints(tmp_path):
    path = tmp_path / "two_knees.urdf"
    path.write_text(humanoid_urdf(Options(extra_knee=True)))
    out = run_cli("robot", "--robot", str(path))
    line = assert_one_line_error(out)
    assert "left_knee_joint" in line and "left_knee_lower_joint" in line


def test_robot_default_is_coman():
    out = run_cli("robot")
    assert out.returncode == 0 and out.stdout.startswith("coman:")


def test_solve_takes_a_robot(tmp_path):
    out = tmp_path / "sol.json"
    res = run_cli("solve", "--robot", "g1", "--task", "standing", "--json", str(out))
    assert res.returncode == 0, res.stderr
    assert json.loads(out.read_text())["robot"] == "g1"


def test_the_shipped_start_is_unavailable_for_a_robot_without_its_model():
    """Not strict: the default start solves and says why; `--strict` refuses with one line. No model is shipped
    for the Talos, so coman's is tried and refused by its fingerprint."""
    res = run_cli("solve", "--robot", "talos", "--task", "standing", "--init", "learned")
    assert res.returncode == 0 and "random_fallback start" in res.stdout and "'talos'" in res.stdout
    line = assert_one_line_error(
        run_cli("solve", "--robot", "talos", "--task", "standing", "--init", "learned", "--strict")
    )
    assert "'coman'" in line and "'talos'" in line


@pytest.mark.parametrize("init", ["learned", "knn"])
def test_the_g1_model_is_shipped_and_serves_the_g1(init):
    """training/pretrained/g1/ is the G1's own model (its fingerprint): a warm start, no fallback."""
    res = run_cli("solve", "--robot", "g1", "--task", "standing", "--init", init, "--strict")
    assert res.returncode == 0, res.stderr
    assert "warm start" in res.stdout and "fallback" not in res.stdout
