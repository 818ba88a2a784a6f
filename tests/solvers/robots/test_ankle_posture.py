"""The Talos's legs end at their ankles (`load_urdf_robot("talos")`, `Limb.sole_height`): its pick_object
optimum puts the left leg at two URDF bounds (hip pitch leg_left_3 -2.095, knee leg_left_4 0), where the real
leg has no room to take up a folded model's error. With the ankle model the mapped posture lands each sole on
its target; folded into the shank (the model before, `ankle=False`) the left sole stays 14.4 mm from it (54 mm
after the verifier's contact-geometry passes, docs/robots-verify.md)."""

from __future__ import annotations

import numpy as np
import pytest

from solvers import PostureProblem, canonical_task
from solvers.robots import load_robot, load_urdf_robot
from solvers.robots.model import robot_fingerprint
from solvers.robots.posture import real_posture

pytest.importorskip("pinocchio")


def placed_pick_object(ankle: bool):
    lumped = load_urdf_robot("talos", ankle=ankle)
    sol = PostureProblem(lumped.model, canonical_task("pick_object", lumped.model), variant="III").solve(seed=0)
    assert sol.success, sol.status
    return lumped, sol, real_posture(lumped, sol, place_contacts=True)


def test_talos_soles_land_on_their_targets_with_the_ankle_model():
    lumped, sol, real = placed_pick_object(ankle=True)
    leg = lumped.model.limbs["lleg"]
    assert leg.sole_height == pytest.approx(0.107, abs=1e-9) and leg.lower.length == pytest.approx(0.325, abs=1e-9)
    assert real.q["leg_left_3_joint"] == pytest.approx(-2.095, abs=1e-6)  # the leg at its two bounds
    assert real.q["leg_left_4_joint"] == pytest.approx(0.0, abs=1e-6)
    for n in ("rleg", "lleg"):
        assert real.placement_errors[n] < 1e-5, n
        ls = sol.limbs[n]
        assert ls.ankle - ls.target == pytest.approx(leg.sole_height * ls.surface_frame[2], abs=1e-6)


def test_the_folded_talos_leg_misses_its_sole_target():
    """The case that must fail: the same task on the folded model leaves the left sole far from its target."""
    _, _, real = placed_pick_object(ankle=False)
    assert real.placement_errors["lleg"] > 0.01


def test_the_g1_keeps_its_folded_legs_and_fingerprint_by_default():
    """The shipped G1 warm-start model records the folded model's fingerprint: the ankle model is an option."""
    g1 = load_robot("g1")
    assert all(limb.sole_height == 0.0 for limb in g1.limbs.values())
    with_ankles = load_robot("g1", ankle=True)
    assert with_ankles.limbs["lleg"].sole_height == pytest.approx(0.0438, abs=1e-4)
    assert robot_fingerprint(with_ankles) != robot_fingerprint(g1)
    assert np.isclose(with_ankles.limbs["lleg"].reach, g1.limbs["lleg"].reach, atol=1e-5)


def test_the_g1_by_its_file_path_keeps_its_folded_legs_as_by_its_name():
    """The default ankle model follows the robot, not how it is named: the G1's own file given by path takes
    the G1's folded legs (and its fingerprint, which its shipped warm-start model carries); another URDF path the
    ankle model."""
    from solvers.robots import default_ankle, resolve_robot

    path = resolve_robot("g1").urdf
    assert default_ankle("g1") is False and default_ankle(path) is False and default_ankle(str(path)) is False
    assert default_ankle(resolve_robot("talos").urdf) is True
    by_path, by_name = load_urdf_robot(path).model, load_robot("g1")
    assert all(leg.sole_height == 0.0 for leg in by_path.limbs.values())
    assert by_path.limbs == by_name.limbs
