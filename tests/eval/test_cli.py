"""The `mol-env` command line, run as a user runs it (a subprocess), exit codes included; the many bad-input
cases run in-process through the same entry point (`tests/eval/cli_run.py`)."""

from __future__ import annotations

import copy
import json
import math
import subprocess
import sys
import time

import pytest

from solvers import PostureProblem, Solution, Task, canonical_task, canonical_task_names, coman
from tests.eval.cli_run import assert_one_line_error, run_cli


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
    usage = run("plot", str(sol_path))
    assert (
        usage.returncode == 2
        and usage.stderr.strip() == "error: usage: mol-env plot SOLUTION.json [MORE.json ...] OUT.png"
    )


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
    path.write_text(
        json.dumps(
            {
                "default_mode": "free",
                "limbs": {
                    "rleg": {
                        "mode": "contact",
                        "target": [0, 0, 0],
                        "surface_frame": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
                        "friction": -1,
                    }
                },
            }
        )
    )
    out = run("solve", "--task-file", str(path))
    assert out.returncode == 2 and "friction must be" in out.stderr


def test_solver_failure_exits_1(tmp_path):
    """Feasible on its face (passes validation) but impossible: one foot on a wall, nothing else."""
    path = tmp_path / "wall.json"
    path.write_text(
        json.dumps(
            {
                "default_mode": "free",
                "limbs": {
                    "lleg": {
                        "mode": "contact",
                        "target": [0, 0.3, 0.3],
                        "surface_frame": [[1, 0, 0], [0, 0, 1], [0, -1, 0]],
                        "friction": 0.3,
                        "contact_type": "point",
                    }
                },
            }
        )
    )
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
    neither = run("verify")
    assert (
        neither.returncode == 2
        and neither.stderr.strip() == "error: give exactly one of --task NAME|all or --solution FILE"
    )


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
        (
            {
                "rleg": {
                    "mode": "contact",
                    "target": [0, 0, 0],
                    "surface_frame": [[1, 0], [0, 1, 0], [0, 0, 1]],
                    "friction": 0.5,
                }
            },
            "3 rows of 3 numbers",
        ),
        ({"rleg": [1, 2]}, "expected an object"),
    ],
)
def test_malformed_task_files_exit_2(tmp_path, limbs, message):
    path = tmp_path / "t.json"
    path.write_text(json.dumps({"default_mode": "free", "limbs": limbs}))
    out = run("solve", "--task-file", str(path))
    assert out.returncode == 2 and message in out.stderr, out.stderr
    path.write_text("[1, 2")
    assert "not valid JSON" in run("solve", "--task-file", str(path)).stderr


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.__setitem__("gravity", [0.0, -9.81]), "gravity must be a list of 3 numbers"),
        (lambda d: d["limbs"]["rleg"].__setitem__("friction", "foo"), "limbs.rleg.friction must be a JSON number"),
        (lambda d: d["limbs"]["rleg"].__setitem__("segments", []), "list of two objects"),
    ],
)
def test_malformed_solution_files_exit_2(tmp_path, inputs, change, message):
    path = tmp_path / "sol.json"
    data = copy.deepcopy(inputs[2])
    change(data)
    path.write_text(json.dumps(data))
    out = run("verify", "--solution", str(path))
    assert out.returncode == 2 and message in out.stderr, out.stderr


# -- Issue 6, inputs that slipped through or crashed: exit 2, one line, before any work -----------------------


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    """A folder with a valid task file, a valid solution file, a plain file and a folder named like a PNG."""
    d = tmp_path_factory.mktemp("inputs")
    task = canonical_task("standing").to_dict()
    sol = json.loads(PostureProblem(coman(), canonical_task("standing"), variant="II").solve(seed=0).to_json())
    (d / "task.json").write_text(json.dumps(task))
    (d / "sol.json").write_text(json.dumps(sol))
    (d / "afile").write_text("")
    (d / "folder.png").mkdir()
    (d / "binary.json").write_bytes(bytes(range(256)))
    return d, task, sol


def _write(path, data):
    path.write_text(json.dumps(data))
    return str(path)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda t: t["limbs"].pop("lleg"), "limb 'lleg' is missing from \"limbs\": give all four limbs"),
        (lambda t: t["limbs"]["rarm"].pop("mode"), "limb 'rarm' has no \"mode\""),
        (lambda t: t["limbs"]["rleg"].__setitem__("friction", "0.8"), "friction must be a JSON number, got '0.8'"),
        (lambda t: t["limbs"]["rleg"].__setitem__("friction", True), "friction must be a JSON number, got True"),
        (lambda t: t["limbs"]["rleg"].__setitem__("friction", 1e308), "friction must be a number in (0, 10]"),
        (lambda t: t["limbs"]["rleg"]["target"].__setitem__(0, 1e308), "is out of range"),
    ],
)
def test_bad_task_file_exits_2_with_one_line(inputs, change, message):
    d, task, _ = inputs
    bad = copy.deepcopy(task)
    change(bad)
    res = run_cli("solve", "--task-file", _write(d / "bad_task.json", bad), "--variant", "II")
    assert message in assert_one_line_error(res)
    assert res.stdout == "", "nothing was solved"


@pytest.mark.parametrize("command", ["plot", "verify"])
@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda s: s["limbs"].pop("larm"), "limb 'larm' is missing from 'limbs'"),
        (lambda s: s["limbs"]["rleg"].pop("joints"), "limbs.rleg.joints is missing"),
        (lambda s: s["limbs"]["rleg"]["force"].__setitem__(0, math.nan), "limbs.rleg.force[0] is not finite"),
        (lambda s: s["limbs"]["rleg"].__setitem__("friction", True), "limbs.rleg.friction must be a JSON number"),
    ],
)
def test_bad_solution_file_exits_2_the_same_for_plot_and_verify(inputs, command, change, message):
    d, _, sol = inputs
    bad = copy.deepcopy(sol)
    change(bad)
    path = _write(d / f"bad_sol_{command}.json", bad)
    args = ("plot", path, str(d / "bad.png")) if command == "plot" else ("verify", "--solution", path)
    assert message in assert_one_line_error(run_cli(*args))
    assert not (d / "bad.png").exists()


@pytest.mark.parametrize(
    "args",
    [
        ("solve", "--task-file", "{d}/binary.json"),
        ("verify", "--solution", "{d}/binary.json"),
        ("plot", "{d}/binary.json", "{d}/out.png"),
    ],
)
def test_binary_file_exits_2(inputs, args):
    d = inputs[0]
    line = assert_one_line_error(run_cli(*(a.format(d=d) for a in args)))
    assert "is not UTF-8 text (byte 0x80 at offset 128); give a JSON file" in line


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("plot", "{d}/sol.json", "{d}/fig.txt"), "the file name must end in .png, .pdf or .svg"),
        (("plot", "{d}/sol.json", "{d}/fig"), "the file name must end in .png, .pdf or .svg"),
        (("solve", "--task", "standing", "--plot", "{d}/fig.jpg"), "--plot {d}/fig.jpg: the file name must end in"),
        (("verify", "--solution", "{d}/sol.json", "--image", "{d}/render.pdf"), "must end in .png"),
        (("verify", "--solution", "{d}/sol.json", "--json", "{d}"), "--json {d} is a folder; give a file name"),
        (("verify", "--solution", "{d}/sol.json", "--image", "{d}/folder.png"), "is a folder"),
        (("verify", "--task", "all", "--image", "{d}/folder.png"), "is a folder"),
        (("verify", "--task", "all", "--image", "{d}/render.png"), "--image {d}/render_standing.png is a folder"),
        (("verify", "--task", "standing", "--json", "{d}/afile/report.json"), "{d}/afile is a file, not a folder"),
        (("solve", "--task", "standing", "--json", "{d}"), "--json {d} is a folder"),
        (("solve", "--task", "standing", "--plot", "{d}/folder.png"), "--plot {d}/folder.png is a folder"),
        (("solve", "--task", "standing", "--json", "{d}/afile/x/sol.json"), "is a file, not a folder"),
        (("plot", "{d}/sol.json", "{d}/folder.png"), "is a folder"),
        (("plot", "{d}/sol.json", "{d}/afile/fig.png"), "is a file, not a folder"),
        (("demo", "--out", "{d}/afile"), "--out {d}/afile is a file; give a folder"),
        (("demo", "--out", "{d}/demo"), "demo writes the file {d}/demo/postures.png, which is a folder"),
        (("demo", "--out", "{d}/afile/demo"), "--out {d}/afile/demo/solutions/quadruped_sym.json: {d}/afile is a file"),
        (("bench", "solve", "--trials", "1", "--json", "{d}"), "--json {d} is a folder"),
        (("bench", "solve", "--trials", "1", "--json", "/dev/null"), "is not a regular file"),
        (("bench", "verify", "--task", "standing", "--json", "{d}"), "--json {d} is a folder"),
        (("bench", "verify", "--task", "moonwalk"), "unknown canonical task 'moonwalk'"),
    ],
)
def test_output_paths_are_checked_before_the_work(inputs, args, message):
    d = inputs[0]
    (d / "demo" / "postures.png").mkdir(parents=True, exist_ok=True)
    (d / "render_standing.png").mkdir(exist_ok=True)
    t0 = time.perf_counter()
    res = run_cli(*(a.format(d=d) for a in args))
    assert message.format(d=d) in assert_one_line_error(res)
    assert res.stdout == "", "no solve, table or figure before the check"
    assert time.perf_counter() - t0 < 5.0


def test_huge_target_prints_one_line_and_no_warning(inputs):
    """As a subprocess: a numpy RuntimeWarning would be on stderr before the message."""
    d, task, _ = inputs
    bad = copy.deepcopy(task)
    bad["limbs"]["rleg"]["target"] = [1e308, 0.0, 0.0]
    out = run("solve", "--task-file", _write(d / "huge.json", bad))
    assert out.returncode == 2
    assert out.stderr.splitlines() == [
        "error: limb 'rleg': target [1e+308, 0.0, 0.0] is out of range: every "
        "coordinate must lie within ±1000 m of the origin"
    ]


def test_binary_task_file_as_a_subprocess(inputs):
    out = run("solve", "--task-file", str(inputs[0] / "binary.json"))
    assert out.returncode == 2 and len(out.stderr.splitlines()) == 1 and "not UTF-8 text" in out.stderr


def test_help_imports_no_heavy_module():
    code = (
        "import sys\nfrom eval.cli import main\ntry:\n    main(['--help'])\nexcept SystemExit:\n    pass\n"
        "heavy = {'casadi', 'scipy', 'matplotlib', 'pybullet'}\n"
        "print(sorted({m.split('.')[0] for m in sys.modules} & heavy))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "[]"


@pytest.mark.parametrize("duration", ["61", "1e308"])
def test_verify_duration_is_bounded(inputs, duration):
    res = run_cli("verify", "--solution", str(inputs[0] / "sol.json"), "--duration", duration)
    assert "is longer than the 60 s this hold test allows" in assert_one_line_error(res)


def test_bench_checks_every_task_name_before_the_first_trial(monkeypatch):
    import eval.bench.solve

    def no_trials(*args, **kwargs):
        raise AssertionError("a trial ran before the task names were checked")

    monkeypatch.setattr(eval.bench.solve, "bench_task", no_trials)
    res = run_cli("bench", "solve", "--task", "standing", "--task", "moonwalk", "--trials", "1")
    assert "unknown canonical task 'moonwalk'" in assert_one_line_error(res)


def test_a_message_with_a_newline_stays_on_one_line(tmp_path):
    res = run_cli("solve", "--task-file", str(tmp_path / "two\nlines.json"))
    assert "cannot read task file" in assert_one_line_error(res)
