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
