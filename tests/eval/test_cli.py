"""The `mol-env` command line, run as a user runs it (a subprocess), exit codes included."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from solvers import Solution, Task, canonical_task_names


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "eval.cli", *args], capture_output=True, text=True, timeout=120)


def test_tasks_lists_the_six_names():
    out = run("tasks")
    assert out.returncode == 0
    assert out.stdout.splitlines()[:6] == canonical_task_names()


def test_task_json_is_a_valid_task_file_and_solves(tmp_path):
    out = run("tasks", "--json", "standing")
    assert out.returncode == 0
    path = tmp_path / "task.json"
    path.write_text(out.stdout)
    assert Task.from_dict(json.loads(out.stdout)).name == "standing"
    sol_path, png = tmp_path / "sol.json", tmp_path / "sol.png"
    res = run("solve", "--task-file", str(path), "--variant", "III", "--json", str(sol_path), "--plot", str(png))
    assert res.returncode == 0, res.stderr
    assert Solution.from_json(sol_path).success
    assert png.stat().st_size > 10_000
    again = tmp_path / "again.png"
    assert run("plot", str(sol_path), str(again)).returncode == 0 and again.exists()
    grid = tmp_path / "grid.png"
    assert run("plot", str(sol_path), str(sol_path), str(grid)).returncode == 0 and grid.exists()
    assert run("plot", str(sol_path)).returncode == 2


def test_robot_json():
    out = run("robot", "--json")
    assert out.returncode == 0 and json.loads(out.stdout)["name"] == "coman"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("solve", "--task", "moonwalk"), "unknown canonical task"),
        (("solve",), "exactly one of"),
        (("plot", "/nonexistent.json", "/tmp/x.png"), "cannot read solution file"),
        (("tasks", "--json", "nope"), "unknown canonical task"),
        (("solve", "--task", "standing", "--variant", "IV"), "variant must be"),
        (("solve", "--task", "standing", "--q-tau", "nan"), "finite"),
        (("solve", "--task", "standing", "--json", "/"), "is a folder"),
        (("verify", "--task", "standing", "--duration", "nan"), "finite and positive"),
    ],
)
def test_bad_input_exits_non_zero_with_one_line(args, message):
    out = run(*args)
    assert out.returncode == 2
    assert message in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_bad_task_file_exits_non_zero(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"limbs": {"rleg": {"mode": "contact", "target": [0, 0, 0],
                                                    "surface_frame": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
                                                    "friction": -1}}}))
    out = run("solve", "--task-file", str(path))
    assert out.returncode == 2 and "friction must be" in out.stderr


def test_solver_failure_exits_1(tmp_path):
    """Feasible on its face (passes validation) but impossible: one foot on a wall, nothing else."""
    path = tmp_path / "wall.json"
    path.write_text(json.dumps({"limbs": {"lleg": {"mode": "contact", "target": [0, 0.3, 0.3],
                                                    "surface_frame": [[1, 0, 0], [0, 0, 1], [0, -1, 0]],
                                                    "friction": 0.3, "contact_type": "point"}}}))
    out = run("solve", "--task-file", str(path), "--variant", "II")
    assert out.returncode == 1, out.stdout + out.stderr
    assert "solver failed" in out.stderr


def test_verify_solution_file_exit_codes(tmp_path):
    sol_path, report = tmp_path / "sol.json", tmp_path / "report.json"
    assert run("solve", "--task", "quadruped_sym", "--variant", "III", "--json", str(sol_path)).returncode == 0
    ok = run("verify", "--solution", str(sol_path), "--json", str(report), "--duration", "1.0")
    assert ok.returncode == 0, ok.stdout + ok.stderr
    assert ok.stdout.startswith("task"), "stdout must hold only the table (no PyBullet banner)"
    assert json.loads(report.read_text())["passed"] is True
    bad = run("verify", "--solution", str(sol_path), "--no-feedforward", "--duration", "1.0")
    assert bad.returncode == 1 and "pd_share" in bad.stderr
    assert run("verify").returncode == 2


def test_verify_inconsistent_solution_file_exits_2(tmp_path):
    sol_path = tmp_path / "sol.json"
    assert run("solve", "--task", "standing", "--variant", "II", "--json", str(sol_path)).returncode == 0
    data = json.loads(sol_path.read_text())
    data["limbs"]["rleg"]["joints"][1][2] += 0.05  # the thigh is now 5 cm too long for the robot
    sol_path.write_text(json.dumps(data))
    out = run("verify", "--solution", str(sol_path))
    assert out.returncode == 2 and "segment" in out.stderr, out.stderr
    wrong = tmp_path / "wrong.json"
    wrong.write_text(json.dumps({"schema": "something/else"}))
    out = run("verify", "--solution", str(wrong))
    assert out.returncode == 2 and "schema" in out.stderr


@pytest.mark.parametrize(
    ("limbs", "message"),
    [
        ({"rleg": {"mode": "contact", "target": [0, 0, 0], "surface_frame": [[1, 0], [0, 1, 0], [0, 0, 1]],
                   "friction": 0.5}}, "3 rows of 3 numbers"),
        ({"rleg": [1, 2]}, "expected an object"),
    ],
)
def test_malformed_task_files_exit_2(tmp_path, limbs, message):
    path = tmp_path / "t.json"
    path.write_text(json.dumps({"limbs": limbs}))
    out = run("solve", "--task-file", str(path))
    assert out.returncode == 2 and message in out.stderr, out.stderr
    path.write_text("[1, 2")
    assert "not valid JSON" in run("solve", "--task-file", str(path)).stderr


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.__setitem__("gravity", [0.0, -9.81]), "'gravity' must be"),
        (lambda d: d["limbs"]["rleg"].__setitem__("friction", "foo"), "'friction' must be a number"),
        (lambda d: d["limbs"]["rleg"].__setitem__("segments", []), "list of two objects"),
    ],
)
def test_malformed_solution_files_exit_2(tmp_path, change, message):
    path = tmp_path / "sol.json"
    assert run("solve", "--task", "standing", "--variant", "II", "--json", str(path)).returncode == 0
    data = json.loads(path.read_text())
    change(data)
    path.write_text(json.dumps(data))
    out = run("verify", "--solution", str(path))
    assert out.returncode == 2 and message in out.stderr, out.stderr
