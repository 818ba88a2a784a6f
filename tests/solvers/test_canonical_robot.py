"""Canonical tasks and task families placed in a robot's dimensions (solvers.robots.dimensions,
solvers.tasks.canonical): coman()'s stay bit-identical, another robot's scale by its own lengths."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest

from solvers.robots.dimensions import RobotDimensions, robot_dimensions
from solvers.robots.model import coman
from solvers.tasks import canonical_task, canonical_task_names
from solvers.tasks.canonical import task_scales
from solvers.tasks.sampling import TaskSampler, family_names

# sha256(json.dumps(task.to_dict(), sort_keys=True))[:16] of the tasks before they took a robot (float repr
# round-trips, so equal digests mean bit-identical coordinates)
UNSCALED = {
    "quadruped_sym": "ab3d8c149a929e6a",
    "quadruped_asym": "d935fade7da6a275",
    "standing": "e7b39c616c37b5cf",
    "single_support": "4a17aa34007c62ea",
    "pick_object": "534fd526474caac2",
    "stairs_walls": "33a19383b8e4eb86",
}
SAMPLED_SEED7 = {  # TaskSampler(family).sample(default_rng(7)), the same digest, before the change
    "quadruped_sym": "962dea61e03b897a",
    "quadruped_asym": "6a6c0c48d386e758",
    "standing": "582969a2b42425ca",
    "single_support": "f15357944c1aa154",
    "pick_object": "83650c8e0f480473",
    "stairs_walls": "315a130c2c573c8e",
}


def digest(task) -> str:
    return hashlib.sha256(json.dumps(task.to_dict(), sort_keys=True).encode()).hexdigest()[:16]


def test_coman_dimensions_are_its_numbers():
    d = robot_dimensions(coman())
    assert d.to_dict() == pytest.approx(RobotDimensions(0.427, 0.35, 0.146, 0.31, 0.30, 0.05).to_dict(), abs=1e-12)
    assert set(d.ratios(d).values()) == {1.0}


@pytest.mark.parametrize("name", canonical_task_names())
def test_coman_tasks_are_bit_identical_with_or_without_the_robot(name):
    plain = canonical_task(name)
    assert digest(plain) == UNSCALED[name]
    assert canonical_task(name, coman()) == plain
    assert canonical_task(name, "coman") == plain
    assert digest(canonical_task(name, coman())) == UNSCALED[name]


@pytest.mark.parametrize("family", family_names())
def test_coman_families_draw_the_same_tasks(family):
    assert digest(TaskSampler(family).sample(np.random.default_rng(7))) == SAMPLED_SEED7[family]
    assert digest(TaskSampler(family, robot=coman()).sample(np.random.default_rng(7))) == SAMPLED_SEED7[family]


def stretched() -> object:
    """coman() with legs 1.5x, hips 2x apart, shoulders 1.2x apart and arms 1.1x: known ratios."""
    from dataclasses import replace

    c = coman()
    limbs = {}
    for n, limb in c.limbs.items():
        if limb.end_effector == "foot":
            up, lo = (replace(s, length=1.5 * s.length) for s in (limb.upper, limb.lower))
            off = (limb.root_offset[0], 2.0 * limb.root_offset[1], limb.root_offset[2])
        else:
            up, lo = (replace(s, length=1.1 * s.length) for s in (limb.upper, limb.lower))
            off = (limb.root_offset[0], 1.2 * limb.root_offset[1], limb.root_offset[2])
        limbs[n] = replace(limb, upper=up, lower=lo, root_offset=off)
    return replace(c, name="stretched", limbs=limbs)


def test_a_robots_tasks_scale_with_its_dimensions():
    robot = stretched()
    s = task_scales(robot)
    assert s["leg"] == pytest.approx(1.5) and s["stance"] == pytest.approx(2.0)
    assert s["shoulders"] == pytest.approx(1.2)
    assert s["body"] == pytest.approx((1.5 * 0.427 + 0.30 + 1.1 * 0.35) / (0.427 + 0.30 + 0.35))
    assert s["shoulder_height"] == pytest.approx((1.5 * 0.427 + 0.30) / 0.727)
    assert s["wall"] == pytest.approx((1.2 * 0.155 + 1.1 * 0.35) / (0.155 + 0.35))
    standing = canonical_task("standing", robot)
    assert standing.limbs["lleg"].point == pytest.approx([0.0, 0.146, 0.0])  # the feet below the hips
    stairs = canonical_task("stairs_walls", robot)
    assert stairs.limbs["lleg"].point == pytest.approx([0.22 * 1.5, 0.18, 0.18])
    assert stairs.limbs["larm"].point == pytest.approx(
        [0.15 * s["body"], 0.32 * s["wall"], 0.65 * s["shoulder_height"]]
    )
    assert "0.18 m step" in stairs.description
    quad = canonical_task("quadruped_sym", robot)
    assert quad.limbs["rarm"].point == pytest.approx([0.25 * s["body"], -0.17 * 1.2, 0.0])
    pick = canonical_task("pick_object", robot)
    assert pick.limbs["rarm"].point == pytest.approx([0.22 * 1.5, -0.20, 0.15])
    for name in canonical_task_names():  # same structure: one built problem serves both robots' tasks
        assert canonical_task(name, robot).structure == canonical_task(name).structure


def test_a_robots_family_draws_around_its_own_step_and_walls():
    robot = stretched()
    sampler = TaskSampler("stairs_walls", robot=robot)
    nominal = canonical_task("stairs_walls", robot)
    assert sampler.nominal == nominal
    for seed in range(5):
        params = sampler.sample(np.random.default_rng(seed)).extra["params"]
        assert abs(params["step_height"] - nominal.limbs["lleg"].point[2]) <= 0.03 + 1e-12
        assert abs(params["wall_distance"] - nominal.limbs["larm"].point[1]) <= 0.02 + 1e-12


def test_g1_and_talos_dimensions_from_their_urdfs():
    pytest.importorskip("pinocchio")
    from solvers.robots import load_robot

    g1, talos = robot_dimensions(load_robot("g1")), robot_dimensions(load_robot("talos"))
    assert g1.leg_length == pytest.approx(0.311 + 0.353, abs=2e-3)
    assert g1.hip_width == pytest.approx(0.232, abs=2e-3)
    assert g1.shoulder_width == pytest.approx(0.288, abs=2e-3)
    assert g1.foot_half_width == pytest.approx(0.0257, abs=1e-3)  # the square inside its corner spheres
    assert talos.leg_length > g1.leg_length > robot_dimensions(coman()).leg_length
    assert canonical_task("standing", "g1").limbs["lleg"].point[1] == pytest.approx(g1.hip_width / 2)
