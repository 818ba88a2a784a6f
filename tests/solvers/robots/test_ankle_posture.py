"""The Talos's legs end at their ankles (`load_urdf_robot("talos")`, `Limb.sole_height`): its pick_object
optimum puts the left leg at two URDF bounds (hip pitch leg_left_3 -2.095, knee leg_left_4 0), where the real
leg has no room to take up a folded model's error. With the ankle model the mapped posture lands each sole on
its target; folded into the shank (the model before, `ankle=False`) the left sole stays 14.4 mm from it (54 mm
after the verifier's contact-geometry passes, docs/robots-verify.md)."""

from __future__ import annotations

import dataclasses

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
    assert leg.sole_height == pytest.approx(0.1074, abs=1e-4)  # the sole frame 0.107 m, its mesh 0.4 mm lower
    assert leg.lower.length == pytest.approx(0.325, abs=1e-9)
    # the leg at its two bounds (within IPOPT's interior approach: 1.1e-6 and 7e-6 rad with the yaw-roll-yaw arms)
    assert real.q["leg_left_3_joint"] == pytest.approx(-2.095, abs=1e-5)
    assert real.q["leg_left_4_joint"] == pytest.approx(0.0, abs=1e-5)
    for n in ("rleg", "lleg"):
        assert real.placement_errors[n] < 1e-5, n
        ls = sol.limbs[n]
        assert ls.ankle - ls.target == pytest.approx(leg.sole_height * ls.surface_frame[2], abs=1e-6)


def test_the_folded_talos_leg_misses_its_sole_target():
    """The case that must fail: the same task on the folded model leaves the left sole far from its target."""
    _, _, real = placed_pick_object(ankle=False)
    assert real.placement_errors["lleg"] > 0.01


def test_the_g1_legs_end_at_their_ankles_and_the_folded_model_is_an_option():
    """Every URDF robot's legs end at their ankles by default (the G1's shipped warm-start model is trained on
    that model); `ankle=False` folds the ankle-to-sole height into the shank, another fingerprint, the same reach."""
    g1 = load_robot("g1")
    assert g1.limbs["lleg"].sole_height == pytest.approx(0.0438, abs=1e-4)
    folded = load_robot("g1", ankle=False)
    assert all(limb.sole_height == 0.0 for limb in folded.limbs.values())
    assert robot_fingerprint(folded) != robot_fingerprint(g1)
    assert np.isclose(folded.limbs["lleg"].reach, g1.limbs["lleg"].reach, atol=1e-5)


def test_a_robot_by_its_file_path_is_the_robot_by_its_name():
    """The G1's own file given by path reads the same model (and fingerprint) as the name `g1`."""
    from solvers.robots import resolve_robot

    by_path, by_name = load_urdf_robot(resolve_robot("g1").urdf).model, load_robot("g1")
    assert by_path.limbs == by_name.limbs
    assert robot_fingerprint(dataclasses.replace(by_path, name="g1")) == robot_fingerprint(by_name)
