"""The generated-URDF verifier with a limb root in another axis order: coman() with yaw-roll-pitch roots (the
Talos hips' order). Its URDF chains the root joints in that order, the solution's angles (in that order) place
the joints where the solution's vectors are, and the posture holds like coman()'s own."""

from __future__ import annotations

import dataclasses

import numpy as np

from eval.verify import posture_from_solution, pybullet_joint_positions, verify_solution
from eval.verify.urdf import joint_names
from solvers import PostureProblem, canonical_task, coman

ORDER = ("yaw", "roll", "pitch")


def robot_in_order():
    base = coman()
    return base.with_changes(limbs={n: dataclasses.replace(limb, root_order=ORDER) for n, limb in base.limbs.items()})


def test_a_yaw_roll_pitch_robot_is_placed_and_holds():
    robot = robot_in_order()
    assert joint_names(robot)[:4] == ["rleg_root_yaw", "rleg_root_roll", "rleg_root_pitch", "rleg_middle"]
    sol = PostureProblem(robot, canonical_task("single_support"), variant="III").solve(seed=0)
    assert sol.success
    post = posture_from_solution(sol, robot)
    assert not post.range_violations
    pos = pybullet_joint_positions(post, robot)
    for limb, ls in sol.limbs.items():  # knees, elbows and ends where the solution has them
        assert np.abs(pos[limb] - ls.joints).max() < 1e-3, limb
    E = np.asarray(sol.torso_frame)  # rows e1, e2, e3
    for limb, ls in sol.limbs.items():  # the feed-forward's root axes: the torso's yaw axis, the segment's pitch
        yaw, roll, pitch = (post.axes[f"{limb}_root_{r}"] for r in ORDER)  # axis, and between them one
        x1, y1 = ls.directions[0], ls.middle_axis  # perpendicular to both (the chain's moving roll axis)
        assert np.allclose(yaw, E[2], atol=1e-9) and np.allclose(pitch, y1, atol=1e-9), limb
        assert abs(roll @ yaw) < 1e-9 and abs(roll @ pitch) < 1e-9, limb
        assert abs(x1 @ y1) < 1e-6
    rep = verify_solution(sol, robot)
    assert rep.passed, rep.failed
