"""Holds of postures with ankles (`Limb.sole_height`): coman() given ankles on the URDF generated from its model,
and the Talos pick_object on its original URDF, which on flat soles holds and with 0.9 of its feed-forward
fails (the negative control); folded into the shank it fell (drift 1.0 m on flat soles, docs/robots-verify.md)."""

from __future__ import annotations

import pytest

from eval.verify import verify_solution
from eval.verify.angles import posture_from_solution
from eval.verify.original_verify import verify_on_original
from solvers import PostureProblem, coman
from solvers.robots import load_urdf_robot
from solvers.tasks import canonical_task
from tests.solvers.test_ankle import slope_task, with_ankles


def test_the_generated_urdf_holds_a_model_with_ankles_on_a_slope():
    """`verify_solution` on coman() given 5 cm ankles: the generated foot holds its sole below the ankle joints
    and their feed-forward carries the sole's moment arm; the left foot on a 15° slope holds, without the
    feed-forward it does not."""
    robot = with_ankles(coman())
    sol = PostureProblem(robot, slope_task(), variant="III").solve(seed=0)
    assert sol.success, sol.status
    post = posture_from_solution(sol, robot)
    assert post.end_points["lleg"] == pytest.approx(sol.limbs["lleg"].target, abs=1e-9)
    report = verify_solution(sol, robot=robot)
    assert report.passed, report.failed
    assert "open_loop" in verify_solution(sol, robot=robot, feedforward=False, duration_s=0.3).failed


def test_talos_pick_object_holds_on_flat_soles_and_0_9_fails():
    pytest.importorskip("pinocchio")
    talos = load_urdf_robot("talos")
    sol = PostureProblem(talos.model, canonical_task("pick_object", talos.model), variant="III").solve(seed=0)
    assert sol.success, sol.status
    report = verify_on_original(talos, sol, flat_soles=True)
    assert report.passed, report.failed
    assert report.criterion("open_loop").value < 0.005
    assert max(report.figures["model_to_robot"]["placement_error_m"].values()) < 1e-4
    scaled = verify_on_original(talos, sol, flat_soles=True, feedforward_scale=0.9, duration_s=0.3)
    assert "open_loop" in scaled.failed


@pytest.mark.parametrize("command", ["verify", "robot"])
def test_the_ankle_options_help_gives_the_default_of_every_urdf_robot(command):
    """`--ankle/--folded-ankle` of `mol-env verify` and `mol-env robot`: the help says what None does
    (`solvers.robots.load_robot`: the ankle model for every URDF robot, the G1 included), not the old G1 exception."""
    import typer.main

    from eval.cli import app
    from solvers.robots import load_robot

    option = next(p for p in typer.main.get_command(app).commands[command].params if p.name == "ankle")
    assert "(--ankle, the default" in option.help and "g1" not in option.help.lower()
    assert option.default is None and load_robot("g1").limbs["lleg"].sole_height > 0  # None: the ankle model
