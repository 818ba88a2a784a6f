"""Local limb frames and joint angles from segment vectors (paper Fig. 4), numerically.

Conventions are those of `solvers.robot`: the upper-segment frame is (z1, y1, -x1) with y1 the middle
joint axis and z1 = x1 × y1; R_torso→limb = Ry(pitch) Rx(roll) Rz(yaw); the middle angle theta has
sin = -x2·z1 and cos = x1·x2.
"""

from __future__ import annotations

import numpy as np

from solvers.robot import Limb

STRAIGHT_TOL = 1e-3  # |x1 × x2| below this: the middle joint is straight and its axis is not defined by x1, x2


def root_and_middle_angles(torso_frame: np.ndarray, x1: np.ndarray, y1: np.ndarray, x2: np.ndarray
                           ) -> dict[str, float]:
    """Joint angles [rad] of one limb. `torso_frame` has rows e1, e2, e3; y1 ⟂ x1 is the middle-joint axis."""
    e1, e2, e3 = torso_frame
    z1 = np.cross(x1, y1)
    roll = float(np.arcsin(np.clip(e2 @ x1, -1.0, 1.0)))
    pitch = float(np.arctan2(-(e1 @ x1), -(e3 @ x1)))
    yaw = float(np.arctan2(e2 @ z1, e2 @ y1))
    middle = float(np.arctan2(-(x2 @ z1), x1 @ x2))
    return {"root_pitch": pitch, "root_roll": roll, "root_yaw": yaw, "middle": middle}


def middle_axis(torso_frame: np.ndarray, x1: np.ndarray, x2: np.ndarray, limb: Limb) -> np.ndarray:
    """Reconstruct the middle-joint axis y1 for a solution that has none (variant II).

    A bent limb fixes the axis up to sign (±x1 × x2 normalised); the sign is the one that bends the joint the
    way the robot's range allows (knees theta > 0, elbows theta < 0). A straight limb leaves the axis free: we
    take the torso's lateral axis e2 projected orthogonally to x1 (zero root yaw).
    """
    n = np.cross(x1, x2)
    norm = float(np.linalg.norm(n))
    if norm > STRAIGHT_TOL:
        y1 = n / norm
        # theta sign: sin(theta) = -x2·(x1 × y1)
        sin_theta = -float(x2 @ np.cross(x1, y1))
        wants_positive = limb.middle.upper > 0 >= limb.middle.lower or limb.middle.lower >= 0
        if (sin_theta > 0) != wants_positive:
            y1 = -y1
        return y1
    e2 = torso_frame[1]
    y1 = e2 - x1 * float(e2 @ x1)
    if np.linalg.norm(y1) < 1e-6:  # limb along e2: any axis ⟂ x1
        y1 = torso_frame[0] - x1 * float(torso_frame[0] @ x1)
    return y1 / np.linalg.norm(y1)


def range_violations(angles: dict[str, float], limb: Limb, tol: float = 1e-4) -> dict[str, float]:
    """Joint name → how far [rad] its angle lies outside the robot's range (only the violated ones)."""
    out = {}
    for name, rng in limb.ranges.items():
        a = angles[name]
        excess = max(rng.lower - a, a - rng.upper)
        if excess > tol:
            out[name] = float(excess)
    return out
