"""PyBullet hold test of solved postures (eval.verify): the six canonical tasks, negative controls, round trips."""

from __future__ import annotations

import copy
import json
import subprocess
import sys
import xml.etree.ElementTree as ET
from dataclasses import replace

import numpy as np
import pytest

from eval.verify import (
    VerifyReport,
    build_urdf,
    format_report_table,
    posture_from_solution,
    pybullet_joint_positions,
    verify_solution,
    write_urdf,
)
from eval.verify.sensitivity import UnscaledSolutionFails, detection_threshold, scaled_feedforward
from solvers import PostureProblem, Solution, Task, canonical_task, canonical_task_names, coman, contact
from solvers.errors import InvalidSolutionError, MolEnvError
from tests.eval.ramp import feet_on_a_ramp

ROBOT = coman()


@pytest.fixture(scope="module")
def solutions() -> dict[str, Solution]:
    out = {}
    for name in canonical_task_names():
        sol = PostureProblem(ROBOT, canonical_task(name), variant="III").solve(seed=0)
        assert sol.success, f"{name}: {sol.status}"
        out[name] = sol
    return out


@pytest.fixture(scope="module")
def reports(solutions: dict[str, Solution]) -> dict[str, VerifyReport]:
    return {name: verify_solution(sol) for name, sol in solutions.items()}


@pytest.mark.parametrize("name", canonical_task_names())
def test_canonical_task_holds(reports: dict[str, VerifyReport], name: str) -> None:
    rep = reports[name]
    assert rep.passed, rep.summary() + "\n" + "\n".join(f"{c.name}: {c.value} ({c.detail})" for c in rep.criteria)
    assert rep.figures["base_drift_m"] < 0.01 and rep.figures["base_rotation_deg"] < 1.0


def test_offscreen_image(solutions: dict[str, Solution], tmp_path) -> None:
    image = tmp_path / "stairs.png"
    rep = verify_solution(solutions["stairs_walls"], image=image, duration_s=0.2)
    assert image.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert rep.figures["unexpected_contacts"] == []


def test_forearm_in_the_wall_is_an_unexpected_contact() -> None:
    """Without the solver's surface-angle margin (eq. 15 as written), the stairs forearm lies in the wall plane."""
    flat_robot = ROBOT.with_changes(limbs={n: replace(lb, min_surface_angle=0.0) for n, lb in ROBOT.limbs.items()})
    flat = PostureProblem(flat_robot, canonical_task("stairs_walls"), variant="III").solve(seed=0)
    in_plane = [
        n for n, ls in flat.limbs.items() if ls.mode == "contact" and abs(ls.directions[1] @ ls.surface_frame[2]) < 1e-3
    ]
    assert in_plane, "eq. 15 no longer becomes active on stairs_walls; this control needs another task"
    rep = verify_solution(flat, flat_robot, duration_s=0.5)
    assert "unexpected_contacts" in rep.failed


# -- negative controls ----------------------------------------------------------------------------------------
def test_fails_without_feedforward(solutions: dict[str, Solution]) -> None:
    for name in ("standing", "single_support"):
        rep = verify_solution(solutions[name], feedforward=False)
        assert not rep.passed
        assert {"pd_share", "open_loop"} <= set(rep.failed)
        assert rep.figures["pd_share"] == pytest.approx(1.0)
    # on one foot the PD alone cannot even keep the posture
    assert "base_rotation" in rep.failed


@pytest.mark.parametrize("scale", [0.9, 1.1])
@pytest.mark.parametrize("name", canonical_task_names())
def test_fails_with_a_feedforward_off_by_ten_percent(solutions: dict[str, Solution], name: str, scale: float) -> None:
    """The stiff PD holds such a posture for 2 s (README); the open-loop phase catches it."""
    sol = scaled_feedforward(solutions[name], scale)
    rep = verify_solution(sol, duration_s=0.1)
    assert "open_loop" in rep.failed, rep.criterion("open_loop")
    assert rep.criterion("solution_statics").passed  # the contact forces still balance gravity on paper


def test_open_loop_reads_the_torque_error(solutions: dict[str, Solution]) -> None:
    """Standing has free arms, whose torque error no contact absorbs: the share grows with the error."""
    shares = [
        verify_solution(scaled_feedforward(solutions["standing"], s), duration_s=0.05).figures["open_loop_share"]
        for s in (1.0, 1.05, 1.1)
    ]
    assert shares[0] < 0.01 < shares[1] < shares[2]


def test_pd_share_is_symmetric_in_the_feedforward_error(solutions: dict[str, Solution]) -> None:
    """×0.8 and ×1.2 leave the PD a like share of the applied torque (measured 14.1 % and 13.6 %; the ankles'
    feed-forward is not scaled); the former Σ|pd| / Σ(|pd| + |ff|) read 14.1 % and 10.7 %."""
    under, over = (
        verify_solution(scaled_feedforward(solutions["standing"], s)).figures["pd_share"] for s in (0.8, 1.2)
    )
    assert abs(under - over) < 0.15 * max(under, over), (under, over)
    assert 0.1 < under < 0.2 and 0.1 < over < 0.2


def test_detection_threshold_scans_both_directions(solutions: dict[str, Solution]) -> None:
    res = detection_threshold(solutions["quadruped_sym"], deltas=(0.1,), duration_s=0.05)
    assert (res.under, res.over, res.both) == (0.1, 0.1, 0.1)
    assert [t["scale"] for t in res.trials] == [1.0, 0.9, 1.1]
    assert res.to_dict()["trials"][0]["passed"] is True
    with pytest.raises(UnscaledSolutionFails, match="unscaled solution fails") as info:
        detection_threshold(scaled_feedforward(solutions["quadruped_sym"], 0.5), deltas=(0.1,), duration_s=0.05)
    assert "open_loop" in info.value.failed
    with pytest.raises(MolEnvError, match="deltas"):
        detection_threshold(solutions["quadruped_sym"], deltas=(1.5,))


def test_pybullet_banner_stays_off_the_terminal() -> None:
    code = "from eval.verify._pybullet import connect, load_pybullet; load_pybullet().disconnect(connect())"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "pybullet" not in out.stdout + out.stderr, (out.stdout, out.stderr)


def _tilted(sol: Solution, angle: float) -> Solution:
    """A rigid copy of a two-feet posture turned by `angle` [rad] about the world y axis through the feet
    (both soles stay on their targets, the CoM moves forward out of the support)."""
    R = np.array([[np.cos(angle), 0.0, np.sin(angle)], [0.0, 1.0, 0.0], [-np.sin(angle), 0.0, np.cos(angle)]])
    out = copy.deepcopy(sol)
    out.base, out.torso_com = R @ sol.base, R @ sol.torso_com
    out.torso_frame = sol.torso_frame @ R.T
    for name, ls in out.limbs.items():
        src = sol.limbs[name]
        ls.joints = src.joints @ R.T
        ls.segments = [{**s, "com": R @ np.asarray(s["com"])} for s in src.segments]
        ls.force, ls.contact_torque = R @ src.force, R @ src.contact_torque
        ls.joint_torques = src.joint_torques @ R.T
        if src.middle_axis is not None:
            ls.middle_axis = R @ src.middle_axis
    return out


def test_fails_with_com_outside_support(solutions: dict[str, Solution]) -> None:
    sol = solutions["standing"]
    tilted = _tilted(sol, np.radians(20.0))
    for name in ("rleg", "lleg"):
        assert np.linalg.norm(tilted.limbs[name].joints[2] - sol.limbs[name].joints[2]) < 1e-9
    assert tilted.com[0] - sol.com[0] > 0.1  # 10 cm forward, the soles reach 5 cm
    rep = verify_solution(tilted)
    assert not rep.passed
    assert {"base_rotation", "base_drift"} <= set(rep.failed)


def test_fails_with_too_little_friction(solutions: dict[str, Solution]) -> None:
    rep = verify_solution(solutions["stairs_walls"], friction_scale=0.1)
    assert not rep.passed
    # the hands, whose forces need μ up to 0.8, cannot hold on the walls; the stiff PD keeps the robot on its feet
    # and takes about half of the joint effort, and the contact forces leave the solution's. Whether a hand also
    # slips by more than 5 mm depends on which stairs_walls optimum the solve reached (5.8 mm on one, 3.9 mm on
    # another), so the test does not ask for it.
    assert {"pd_share", "contact_forces"} <= set(rep.failed)
    assert rep.settings["friction_used"]["larm"] == pytest.approx(0.08)


# -- kinematics, URDF, errors, report -------------------------------------------------------------------------
@pytest.mark.parametrize("name", canonical_task_names())
def test_angles_round_trip_through_pybullet(solutions: dict[str, Solution], name: str) -> None:
    sol = solutions[name]
    post = posture_from_solution(sol, ROBOT)
    pos = pybullet_joint_positions(post, ROBOT)
    for limb, ls in sol.limbs.items():
        assert np.abs(pos[limb] - ls.joints).max() < 1e-3, limb
    assert not post.range_violations


def test_variant_ii_solution_round_trips() -> None:
    sol = PostureProblem(ROBOT, canonical_task("quadruped_sym"), variant="II").solve(seed=0)
    assert all(ls.middle_axis is None for ls in sol.limbs.values())
    pos = pybullet_joint_positions(posture_from_solution(sol, ROBOT), ROBOT)
    for limb, ls in sol.limbs.items():
        assert np.abs(pos[limb] - ls.joints).max() < 1e-3, limb


def test_feet_flat_on_their_surfaces(solutions: dict[str, Solution]) -> None:
    post = posture_from_solution(solutions["stairs_walls"], ROBOT)
    for limb in ("rleg", "lleg"):
        nz = solutions["stairs_walls"].limbs[limb].surface_frame[2]
        assert post.link_frames[f"{limb}_foot"][:, 2] @ nz == pytest.approx(1.0, abs=1e-9)


def test_urdf_is_deterministic_and_keeps_the_mass(tmp_path) -> None:
    a, b = build_urdf(ROBOT), build_urdf(coman())
    assert a == b
    assert write_urdf(ROBOT, directory=tmp_path) == write_urdf(ROBOT, directory=tmp_path)
    root = ET.fromstring(a)
    total = sum(float(m.get("value")) for m in root.iter("mass"))
    assert total == pytest.approx(ROBOT.total_mass, abs=1e-9)
    joints = {j.get("name"): j for j in root.iter("joint")}
    knee = joints["rleg_middle"].find("limit")
    assert float(knee.get("lower")) == ROBOT.limbs["rleg"].middle.lower
    assert float(knee.get("effort")) == ROBOT.limbs["rleg"].torque_limit
    assert [j.get("name") for j in root.iter("joint")][:3] == [
        "rleg_root_pitch",
        "rleg_root_roll",
        "rleg_root_yaw",
    ]


def test_inconsistent_solution_raises(solutions: dict[str, Solution]) -> None:
    bad = copy.deepcopy(solutions["standing"])
    bad.limbs["rleg"].joints[2] = bad.limbs["rleg"].joints[2] + np.array([0.0, 0.0, 0.02])
    with pytest.raises(InvalidSolutionError, match="segment"):
        verify_solution(bad)
    assert issubclass(InvalidSolutionError, MolEnvError)


def test_report_json_and_table(reports: dict[str, VerifyReport], tmp_path) -> None:
    rep = reports["standing"]
    path = tmp_path / "verify.json"
    rep.to_json(path)
    data = json.loads(path.read_text())
    assert data["passed"] is True and data["task"] == "standing"
    assert {c["name"] for c in data["criteria"]} >= {"base_drift", "slip", "pd_share", "contact_forces"}
    assert VerifyReport.from_dict(data).to_dict() == data
    table = format_report_table(reports)
    for name in canonical_task_names():
        assert name in table
    assert "PASS" in table


def test_fails_a_solution_that_is_not_an_equilibrium_on_paper(solutions: dict[str, Solution]) -> None:
    bad = copy.deepcopy(solutions["standing"])
    bad.limbs["rleg"].force = bad.limbs["rleg"].force * 1.1  # 10 % more push than gravity needs
    rep = verify_solution(bad, duration_s=0.2)
    assert "solution_statics" in rep.failed


def test_fails_a_solution_the_solver_reported_as_failed(solutions: dict[str, Solution]) -> None:
    bad = copy.deepcopy(solutions["quadruped_sym"])
    bad.success, bad.status = False, "Maximum_Iterations_Exceeded"
    rep = verify_solution(bad, duration_s=0.2)
    assert rep.failed == ["solver_success"]


def test_both_feet_on_a_ramp_through_the_ground_hold() -> None:
    sol = PostureProblem(ROBOT, feet_on_a_ramp(10.0), variant="III").solve(seed=0)
    assert sol.success, sol.status
    rep = verify_solution(sol)
    assert rep.passed, rep.summary() + str([(c.name, c.detail) for c in rep.criteria if not c.passed])


def test_feet_on_two_close_tilted_stones_get_disjoint_slabs() -> None:
    """12.8 cm apart on stones tilted 6-9° in different directions: a slab per sole, turned with it, stops short
    of the other sole (slabs sized for any yaw overlapped and the feet stood on each other's stone)."""
    task = Task(
        "stones",
        {
            "rleg": contact((-0.039, -0.072, 0.0), normal=(0.13, -0.101, 0.986), contact_type="patch"),
            "lleg": contact((-0.027, 0.056, 0.0), normal=(0.121, 0.004, 0.993), contact_type="patch"),
        },
    )
    sol = PostureProblem(ROBOT, task, variant="III").solve(seed=0)
    assert sol.success, sol.status
    rep = verify_solution(sol)
    assert rep.passed, rep.summary() + str([(c.name, c.detail) for c in rep.criteria if not c.passed])
    slabs = {s["limbs"][0]: s for s in rep.scene if s["kind"] == "slab"}
    for a, b in (("rleg", "lleg"), ("lleg", "rleg")):
        frame, centre = np.asarray(slabs[a]["frame"]), np.asarray(slabs[a]["point"])
        uv = np.abs(frame[:2] @ (sol.limbs[b].target - centre))
        assert np.any(uv > np.asarray(slabs[a]["half_extents"]) + 0.05), (a, uv, slabs[a]["half_extents"])


def test_foot_on_the_ground_beside_a_stone_tilted_through_it() -> None:
    """The ground plane cut through the tilted stone, and its foot stood on the ground's edge (fell, 8 criteria)."""
    a = np.radians(5.0)
    task = Task(
        "mixed",
        {
            "rleg": contact((0.0, -0.08, 0.0), contact_type="patch"),
            "lleg": contact((0.0, 0.08, 0.0), normal=(np.sin(a), 0.0, np.cos(a)), contact_type="patch"),
        },
    )
    sol = PostureProblem(ROBOT, task, variant="III").solve(seed=0)
    assert sol.success, sol.status
    rep = verify_solution(sol)
    assert rep.passed, rep.summary() + str([(c.name, c.detail) for c in rep.criteria if not c.passed])
    ground = next(s for s in rep.scene if s["kind"] == "ground")
    assert ground["limbs"] == ["rleg"] and ground["clear_of"] == ["lleg"]
    assert any("lleg" in note for note in rep.notes)
