"""Local limb frames and joint angles from segment vectors (paper Fig. 4), numerically.

Conventions are those of `solvers.robots.model`: the upper-segment frame is (z1, y1, -x1) with y1 the middle
joint axis and z1 = x1 × y1; R_torso→limb is the product of three axis rotations in the limb's root order
(`Limb.root_order`, `solvers.robots.euler`; coman()'s Ry(pitch) Rx(roll) Rz(yaw)); the middle angle theta has
sin = -x2·z1 and cos = x1·x2.
"""

from __future__ import annotations

import numpy as np

from solvers.robots.euler import DEFAULT_ORDER, root_angles
from solvers.robots.model import Limb
from solvers.vectors import cross3

BENT_TOL = 0.05  # |x1 × x2| (≈ 3°) above which x1, x2 define the middle-joint axis up to sign


def root_and_middle_angles(
    torso_frame: np.ndarray,
    x1: np.ndarray,
    y1: np.ndarray,
    x2: np.ndarray,
    order: tuple[str, str, str] = DEFAULT_ORDER,
) -> dict[str, float]:
    """Joint angles [rad] of one limb, the root's in `order` (the limb's `root_order`). `torso_frame` has rows
    e1, e2, e3; y1 ⟂ x1 is the middle-joint axis."""
    root = root_angles(torso_frame, x1, y1, order)
    return {
        "root_pitch": root["root_pitch"],
        "root_roll": root["root_roll"],
        "root_yaw": root["root_yaw"],
        "middle": middle_angle(x1, x2, y1),
    }


def middle_angle(x1: np.ndarray, x2: np.ndarray, y1: np.ndarray) -> float:
    """The middle joint's angle [rad] between the unit segments x1, x2 about the axis y1 ⟂ x1: sin = -x2·z1,
    cos = x1·x2 with z1 = x1 × y1."""
    return float(np.arctan2(-(x2 @ cross3(x1, y1)), x1 @ x2))


def middle_axis(torso_frame: np.ndarray, x1: np.ndarray, x2: np.ndarray, limb: Limb) -> np.ndarray:
    """Reconstruct the middle-joint axis y1 (⟂ x1) for a solution that has none (variant II).

    Candidates: ±(x1 × x2) normalised when the limb is bent by more than BENT_TOL (these make the middle joint
    exactly 1-DOF), and the torso's lateral axis e2 projected orthogonally to x1 (zero root yaw; exact for a
    straight limb, where x1 × x2 is numerically arbitrary). The candidate whose joint angles leave the robot's
    ranges least wins; ties go to the first (bent candidates first).
    """
    e1, e2 = torso_frame[0], torso_frame[1]
    candidates = []
    n = cross3(x1, x2)
    if float(np.linalg.norm(n)) > BENT_TOL:
        n = n / np.linalg.norm(n)
        candidates += [n, -n]
    lateral = e2 - x1 * float(e2 @ x1)
    if np.linalg.norm(lateral) < 1e-6:  # limb along e2: fall back on e1
        lateral = e1 - x1 * float(e1 @ x1)
    candidates.append(lateral / np.linalg.norm(lateral))

    def cost(y1: np.ndarray) -> float:
        angles = root_and_middle_angles(torso_frame, x1, y1, x2, limb.root)
        return sum(range_violations(angles, limb, tol=0.0).values()) + float(abs(x2 @ y1))

    return min(candidates, key=cost)


def solution_middle_axis(
    torso_frame: np.ndarray, x1: np.ndarray, x2: np.ndarray, limb: Limb, given: np.ndarray | None
) -> np.ndarray:
    """The middle-joint axis of a solved limb: `given` (variants I/III) or `middle_axis` (variant II), made
    exactly orthogonal to x1 and unit."""
    y1 = np.asarray(given if given is not None else middle_axis(torso_frame, x1, x2, limb), dtype=float)
    y1 = y1 - x1 * float(y1 @ x1)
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
