"""The verifier on the robot's own URDF (eval.verify.original_verify): the same criteria and report as for
coman(), the real robot's feed-forward, and the feed-forward x0.9 that the open-loop criterion must catch."""

from __future__ import annotations

import json

import numpy as np
import pytest

from eval.verify.report import Thresholds
from solvers import PostureProblem
from solvers.robots import load_urdf_robot
from solvers.tasks import canonical_task
from tests.eval.cli_run import run_cli
from tests.robot_solutions import canonical_solution

pin = pytest.importorskip("pinocchio")


@pytest.fixture(scope="module")
def g1():
    return load_urdf_robot("g1")


@pytest.fixture(scope="module")
def single_support(g1):
    return canonical_solution("g1", "single_support")


@pytest.fixture(scope="module")
def held(g1, single_support):
    from eval.verify.original_verify import verify_on_original

    return verify_on_original(g1, single_support)


def test_g1_single_support_holds_on_its_own_urdf(held, g1):
    assert held.passed, held.failed
    assert [c.name for c in held.criteria][:4] == ["solver_success", "solution_statics", "joint_ranges", "base_drift"]
    assert {c.name: c.threshold for c in held.criteria}["open_loop"] == Thresholds().open_loop_share
    assert held.settings["original_urdf"] == g1.source and held.settings["feedforward_scale"] == 1.0
    assert set(held.joint_angles) == {j.name for info in g1.limbs.values() for j in info.joints} | set(g1.locked)
    # the PyBullet contact force under the one foot carries the real robot's weight
    assert np.linalg.norm(held.figures["pybullet_forces_n"]["lleg"]) == pytest.approx(g1.model.weight, rel=0.05)


def test_the_report_has_the_model_to_robot_gap(held, g1):
    gap = held.figures["model_to_robot"]
    assert 0.0 < gap["com_shift_m"] < 0.02  # the lumped CoM is not the real one, by millimetres here
    moment = np.linalg.norm(gap["base_moment_nm"])
    assert gap["base_moment_as_com_offset_m"] == pytest.approx(moment / g1.model.weight)
    assert np.linalg.norm(gap["base_force_n"]) < 1e-6 * g1.model.weight  # the masses agree
    joint = gap["largest_torque_gap"]["joint"]
    assert abs(gap["torque_gap_nm"][joint]) == max(abs(v) for v in gap["torque_gap_nm"].values())
    assert gap["highest_torque_over_limit"]["ratio"] < 1.0
    assert gap["balancing_wrench_change"]["lleg"]["force_over_weight"] < 0.05
    json.dumps(held.to_dict())  # the report, gap included, is JSON


def test_feedforward_scaled_by_0_9_fails_the_open_loop_criterion(g1, single_support, held):
    """The negative control on the original URDF: 10 % less feed-forward leaves torques that neither gravity
    nor the contacts balance; the open-loop phase (30 ms, independent of the hold's duration) sees it."""
    from eval.verify.original_verify import verify_on_original

    weak = verify_on_original(g1, single_support, feedforward_scale=0.9, duration_s=0.05)
    assert weak.settings["feedforward_scale"] == 0.9
    assert not weak.criterion("open_loop").passed
    assert weak.criterion("open_loop").value > 5 * held.criterion("open_loop").value
    assert held.criterion("open_loop").passed


def test_a_solution_of_another_robot_is_refused(g1):
    from eval.verify.original_verify import verify_on_original
    from solvers.errors import InvalidSolutionError
    from solvers.robots import load_robot

    sol = PostureProblem(load_robot("coman"), canonical_task("standing"), variant="II").solve(seed=0)
    with pytest.raises(InvalidSolutionError, match="coman"):
        verify_on_original(g1, sol)


def test_cli_verify_takes_a_robot(tmp_path):
    out = tmp_path / "report.json"
    res = run_cli("verify", "--robot", "g1", "--task", "single_support", "--duration", "0.5", "--json", str(out))
    assert res.returncode == 0, res.stdout + res.stderr
    data = json.loads(out.read_text())
    assert data["robot"] == "g1" and data["passed"] and "model_to_robot" in data["figures"]
    assert data["settings"]["original_urdf"].endswith(".urdf")


def test_contacts_placed_half_a_millimetre_off_their_surfaces_fail_the_open_loop(monkeypatch):
    """On all fours the G1's hands land on their surfaces within `GEOMETRY_TOL` (0.01 mm) and the open loop
    passes; accepting 0.5 mm (the old tolerance: the hands started 0.08-0.15 mm deep) it fails on the impulse
    that pushes them out at release. Measured on the folded G1 (`ankle=False`), whose first placement left its
    hands that deep; with the ankle model's posture the first pass lands them within 0.011 mm."""
    import eval.verify.original_verify as original_verify

    g1 = load_urdf_robot("g1", ankle=False)

    sol = PostureProblem(g1.model, canonical_task("quadruped_sym", g1.model), variant="III").solve(seed=0)
    placed = original_verify.verify_on_original(g1, sol, duration_s=0.05)  # the open loop does not depend on it
    distances = placed.figures["model_to_robot"]["contact_geometry_distance_m"]
    assert max(abs(d) for d in distances.values()) <= original_verify.GEOMETRY_TOL
    assert placed.criterion("open_loop").passed
    monkeypatch.setattr(original_verify, "GEOMETRY_TOL", 5e-4)
    loose = original_verify.verify_on_original(g1, sol, duration_s=0.05)
    assert max(abs(d) for d in loose.figures["model_to_robot"]["contact_geometry_distance_m"].values()) > 5e-5
    assert not loose.criterion("open_loop").passed
