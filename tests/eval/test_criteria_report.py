"""The hold criteria as a reader of the report sees them (`eval.verify.criteria.hold_criteria`): for measurements
chosen by hand, every criterion's value, threshold, verdict, unit and detail line, written out in full here.

The solution is a real one (standing); the simulation's measurements are made up, so that each number in a
detail line is known: a foot that slid 1.2 mm, a left foot that lost load at 0.512 s, a forearm touching the
ground, three unbalanced joints in the open loop, a right foot 1 N off in x.
"""

from __future__ import annotations

import numpy as np
import pytest

from eval.verify.angles import posture_from_solution
from eval.verify.criteria import hold_criteria
from eval.verify.report import Thresholds
from solvers import PostureProblem, canonical_task, coman

ROBOT = coman()
W = ROBOT.weight  # [N]


@pytest.fixture(scope="module")
def standing():
    sol = PostureProblem(ROBOT, canonical_task("standing"), variant="III").solve(seed=0)
    assert sol.success
    return sol, posture_from_solution(sol, ROBOT)


def measurements(sol):
    hold = {
        "base_drift_m": 0.001,
        "base_rotation_deg": 0.2,
        "slip_m": {"rleg": 0.0012, "lleg": 0.0004},
        "contact_fraction": {"rleg": 1.0, "lleg": 0.94},
        "contact_lost_at_s": {"lleg": 0.512},
        "unexpected_contacts": [
            {"link": "rarm_lower", "surface": "ground", "first_time_s": 0.25, "max_normal_force": 1.5}
        ],
        "pd_share": 0.02,
        "total_force": [1.0, -2.0, W + 2.0],
        "pybullet_forces": {
            "rleg": (sol.limbs["rleg"].force + np.array([1.0, 0.0, 0.0])).tolist(),
            "lleg": sol.limbs["lleg"].force.tolist(),
        },
    }
    open_loop = {
        "unbalanced_share": 0.004,
        "unbalanced_torques_nm": {"rleg_knee": 0.01, "lleg_hip_pitch": -0.03, "rarm_elbow": 0.002, "larm_elbow": 0.0},
        "feedforward_abs_sum_nm": 25.0,
    }
    return hold, open_loop


def test_every_criterion_reads_as_written(standing):
    sol, post = standing
    hold, open_loop = measurements(sol)
    th = Thresholds()
    got = hold_criteria(sol, ROBOT, post, hold, open_loop, th)
    net_f, net_m = sol.net_wrench()
    statics = max(np.linalg.norm(net_f), np.linalg.norm(net_m)) / W
    assert not post.range_violations  # the standing optimum is inside every range
    expected = [
        ("solver_success", 1.0, 1.0, True, "bool", sol.status),
        (
            "solution_statics",
            statics,
            1e-3,
            True,
            "fraction of weight",
            f"net force {np.round(net_f, 3).tolist()} N, net moment {np.round(net_m, 3).tolist()} N·m",
        ),
        ("joint_ranges", 0.0, 1e-3, True, "rad", "all angles in range"),
        ("base_drift", 0.001, 0.01, True, "m", ""),
        ("base_rotation", 0.2, 1.0, True, "deg", ""),
        ("slip", 0.0012, 0.005, True, "m", "mm: rleg 1.20, lleg 0.40"),
        ("contacts_kept", 0.94, 0.95, False, "fraction", "rleg 1.00, lleg 0.94; lost at lleg 0.512 s"),
        ("unexpected_contacts", 1.0, 0.0, False, "count", "rarm_lower-ground from 0.250 s, up to 1.5 N"),
        (
            "open_loop",
            0.004,
            0.01,
            True,
            "fraction of feed-forward",
            "unbalanced 0.042 N·m of 25.000 N·m feed-forward; largest: lleg_hip_pitch -0.030, rleg_knee 0.010, "
            "rarm_elbow 0.002",
        ),
        ("pd_share", 0.02, 0.15, True, "fraction of applied torque", ""),
        (
            "total_force",
            3.0 / W,
            0.05,
            True,
            "fraction of weight",
            f"sum [1.0, -2.0, {W + 2.0:.1f}] N vs weight {W:.1f} N",
        ),
        ("contact_forces", 1.0 / W, 0.05, True, "fraction of weight", f"rleg {100.0 / W:.1f}, lleg 0.0 (% of weight)"),
    ]
    assert [c.name for c in got] == [e[0] for e in expected]
    for c, (name, value, threshold, passed, unit, detail) in zip(got, expected, strict=True):
        assert (c.value, c.threshold) == (pytest.approx(value, rel=1e-12, abs=1e-15), pytest.approx(threshold)), name
        assert (c.passed, c.unit, c.detail) == (passed, unit, detail), name
        assert isinstance(c.value, float) and isinstance(c.threshold, float) and isinstance(c.passed, bool), name


def test_an_unloaded_contact_is_named_and_not_counted(standing):
    """A foot whose solved normal force is under 2 % of the weight is not held to the contacts-kept fraction;
    the detail says it is unloaded in the solution."""
    sol, post = standing
    hold, open_loop = measurements(sol)
    th = Thresholds(loaded_contact=0.6)  # each foot carries about half the weight: neither counts as loaded now
    kept = next(c for c in hold_criteria(sol, ROBOT, post, hold, open_loop, th) if c.name == "contacts_kept")
    assert (kept.value, kept.passed) == (1.0, True)
    assert kept.detail == "; rleg unloaded in the solution; lleg unloaded in the solution; lost at lleg 0.512 s"


def by_name(criteria) -> dict:
    return {c.name: c for c in criteria}


def test_a_failed_solve_fails_its_own_criteria(standing):
    """A solve stopped after 3 iterations is not a success: solver_success reads 0 against a minimum of 1 (a
    failure, not a pass below a maximum)."""
    sol, post = standing
    failed = PostureProblem(ROBOT, canonical_task("standing"), variant="III", ipopt_options={"max_iter": 3}).solve(
        seed=0, fallback=False
    )
    assert not failed.success
    hold, open_loop = measurements(sol)
    success = by_name(hold_criteria(failed, ROBOT, post, hold, open_loop, Thresholds()))["solver_success"]
    assert (success.value, success.threshold, success.passed, success.detail) == (0.0, 1.0, False, failed.status)


def test_an_unbalanced_solution_shows_its_net_wrench_to_the_millinewton(standing):
    """A solution whose right-foot force is edited by (0.0123, −0.5, 0) N is out of balance by that much; the
    statics detail rounds the net force and moment to 3 decimals."""
    import dataclasses

    sol, post = standing
    rleg = dataclasses.replace(sol.limbs["rleg"], force=sol.limbs["rleg"].force + np.array([0.0123, -0.5, 0.0]))
    edited = dataclasses.replace(sol, limbs=sol.limbs | {"rleg": rleg})
    net_f, net_m = edited.net_wrench()
    np.testing.assert_allclose(net_f, [0.0123, -0.5, 0.0], atol=1e-9)
    hold, open_loop = measurements(sol)
    statics = by_name(hold_criteria(edited, ROBOT, post, hold, open_loop, Thresholds()))["solution_statics"]
    assert statics.value == pytest.approx(max(np.linalg.norm(net_f), np.linalg.norm(net_m)) / W, rel=1e-12)
    assert not statics.passed
    f_text, m_text = np.round(net_f, 3).tolist(), np.round(net_m, 3).tolist()
    assert f_text[:2] == [0.012, -0.5] and np.abs(np.round(net_m, 3) - np.round(net_m, 4)).max() > 0
    assert statics.detail == f"net force {f_text} N, net moment {m_text} N·m"


def test_details_of_a_second_set_of_measurements(standing):
    """Other numbers, chosen so that each scale and rounding shows: a 12.5 mm slip, no contact lost, no or two
    unexpected contacts, two joints out of range, a 30 N contact force error, a total force with two decimals."""
    import dataclasses

    sol, post = standing
    hold, open_loop = measurements(sol)
    hold |= {
        "slip_m": {"rleg": 0.0125, "lleg": 0.0},
        "contact_fraction": {"rleg": 1.0, "lleg": 1.0},
        "contact_lost_at_s": {},
        "unexpected_contacts": [],
        "total_force": [1.23, 0.0, W],
        "pybullet_forces": {
            "rleg": (sol.limbs["rleg"].force + np.array([0.0, 30.0, 0.0])).tolist(),
            "lleg": sol.limbs["lleg"].force.tolist(),
        },
    }
    ranged = dataclasses.replace(post, range_violations={"rleg_knee": 0.0123, "larm_elbow": 0.5})
    got = by_name(hold_criteria(sol, ROBOT, ranged, hold, open_loop, Thresholds()))
    assert (got["slip"].value, got["slip"].passed) == (0.0125, False)
    assert got["slip"].detail == "mm: rleg 12.50, lleg 0.00"
    assert got["contacts_kept"].detail == "rleg 1.00, lleg 1.00"
    assert (got["unexpected_contacts"].value, got["unexpected_contacts"].detail) == (0.0, "none")
    assert (got["joint_ranges"].value, got["joint_ranges"].passed) == (0.5, False)
    assert got["joint_ranges"].detail == "rleg_knee +0.012, larm_elbow +0.500"
    assert got["contact_forces"].value == pytest.approx(30.0 / W, rel=1e-12)
    assert (
        got["contact_forces"].detail
        == f"rleg {3000.0 / W:.1f}, lleg 0.0 (% of weight)"
        == "rleg 10.2, lleg 0.0 (% of weight)"
    )
    assert got["total_force"].detail == f"sum [1.2, 0.0, {W:.1f}] N vs weight {W:.1f} N"
    two = [
        {"link": "rarm_lower", "surface": "ground", "first_time_s": 0.25, "max_normal_force": 1.5},
        {"link": "torso", "surface": "wall", "first_time_s": 1.0, "max_normal_force": 20.0},
    ]
    got = by_name(hold_criteria(sol, ROBOT, post, hold | {"unexpected_contacts": two}, open_loop, Thresholds()))
    assert got["unexpected_contacts"].value == 2.0
    assert got["unexpected_contacts"].detail == (
        "rarm_lower-ground from 0.250 s, up to 1.5 N; torso-wall from 1.000 s, up to 20.0 N"
    )


def test_a_contact_exactly_at_the_loaded_threshold_is_not_loaded(standing):
    """Loaded means a solved normal force strictly above `loaded_contact` × weight."""
    sol, post = standing
    hold, open_loop = measurements(sol)
    normal = float(sol.limbs["rleg"].force @ np.asarray(sol.limbs["rleg"].surface_frame)[2])
    share = normal / W
    while share * W < normal:  # the float whose product with W is the normal force itself
        share = np.nextafter(share, 1.0)
    while share * W > normal:
        share = np.nextafter(share, 0.0)
    assert share * W == normal
    kept = by_name(hold_criteria(sol, ROBOT, post, hold, open_loop, Thresholds(loaded_contact=float(share))))
    assert "rleg unloaded in the solution" in kept["contacts_kept"].detail
