"""How well a lumped limb's root ranges (in its `root_order`) match the real root joints' reach (docs/robots.md,
"Root limits in the robot's own axis order"). Needs the `robots` extra.

    python examples/robots_root_reach.py g1 talos          # a few seconds per robot

For the left leg and arm of each robot:
* model → real: root angles drawn uniformly in the model's ranges; the share whose upper-segment frame the real
  root joints cannot reach within their URDF ranges (`root_and_middle_joints`' miss > 0.1°), and the misses;
* real → model: real root joint angles drawn in the box the model's ranges imply for them (each joint's angle is
  the model angle of its role minus the reference angle, times its sign); the share of the real frames whose
  model angles (read in the limb's order) leave the model's ranges, and how far those angles are from the
  per-joint map (0 when the map is exact: axes along the torso's, the limb straight at the reference).
Limbs whose root has an axis no joint has (a bounding box) get only the first.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from solvers.robots import load_urdf_robot
from solvers.robots.euler import order_keys
from solvers.robots.geometry import rotations, wrap
from solvers.robots.kinematics import root_and_middle_angles
from solvers.robots.posture import model_frame, root_and_middle_joints

SAMPLES = 300


def model_to_real(info, limb, rng: np.random.Generator) -> str:
    misses = []
    for _ in range(SAMPLES):
        angles = {k: rng.uniform(r.lower, r.upper) for k, r in limb.ranges.items()}
        misses.append(math.degrees(root_and_middle_joints(info, angles)[1]))
    m = np.array(misses)
    return f"unreachable {np.mean(m > 0.1) * 100:.1f} % (miss p90 {np.percentile(m, 90):.1f}°, max {m.max():.1f}°)"


def real_to_model(info, limb, rng: np.random.Generator) -> str:
    order, root = limb.root_order, info.joints[:3]
    if tuple(j.role for j in root) != order or "bounding_box" in info.range_method.values():
        return "bounding box: no per-joint map"
    L0 = model_frame(info.reference_angles, limb.root)
    x0, y0 = -L0[:, 2], L0[:, 1]
    ref = info.reference_angles
    errors, outside = [], 0
    for _ in range(SAMPLES):
        turns, expect = [], {}
        for j, key in zip(root, order_keys(order), strict=True):  # each joint's angle by position in the order
            r = limb.ranges[key]
            lo, hi = sorted(((r.lower - ref[key]) * j.sign, (r.upper - ref[key]) * j.sign))
            turn = rng.uniform(max(lo, j.urdf_range[0] - j.reference), min(hi, j.urdf_range[1] - j.reference))
            turns.append(turn)
            expect[key] = ref[key] + j.sign * turn
        R = np.eye(3)
        for j, turn in zip(root, turns, strict=True):
            R = R @ rotations(np.asarray(j.axis), np.array([turn]))[0]
        got = root_and_middle_angles(np.eye(3), R @ x0, R @ y0, R @ x0, limb.root)
        errors.append(math.degrees(max(abs(float(wrap(got[k] - v))) for k, v in expect.items())))
        outside += any(not limb.ranges[k].contains(got[k]) for k in expect)
    e = np.array(errors)
    return f"outside the model's ranges {outside / SAMPLES * 100:.1f} % (angle error median {np.median(e):.1f}°)"


def main(robots: list[str]) -> None:
    print("| robot | limb | root order | model → real | real → model |")
    print("|---|---|---|---|---|")
    for name in robots:
        lumped = load_urdf_robot(name)
        for limb_name in ("lleg", "larm"):
            info, limb = lumped.limbs[limb_name], lumped.model.limbs[limb_name]
            rng = np.random.default_rng(0)
            cells = (model_to_real(info, limb, rng), real_to_model(info, limb, rng))
            print(f"| {name} | {limb_name} | {'-'.join(limb.root_order)} | {cells[0]} | {cells[1]} |")


if __name__ == "__main__":
    main(sys.argv[1:] or ["g1", "talos"])
