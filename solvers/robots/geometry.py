"""Small geometry and range helpers of the URDF lumping: lines, rotations, fitting ranges to the NLP."""

from __future__ import annotations

import math

import numpy as np

# The NLP encodes a joint range as two half-planes on (sin, cos), so a range must be narrower than pi, and the
# root roll must lie inside (-pi/2, pi/2) (solvers.robots.model.validate_robot); URDF ranges are fitted with a margin.
RANGE_MARGIN = 0.05  # [rad]
MAX_WIDTH = math.pi - RANGE_MARGIN
MAX_ROLL = math.pi / 2 - RANGE_MARGIN
MAX_WIDE = 2 * math.pi - RANGE_MARGIN  # a proper Euler root's first and last angles ("wide", solvers.vector.nlp)
PITCH_EXTENSION = 0.5  # [rad] backward swing kept beyond the reference when a root pitch range must shrink


def closest_point_of_lines(p1: np.ndarray, d1: np.ndarray, p2: np.ndarray, d2: np.ndarray) -> np.ndarray | None:
    """Midpoint of the common perpendicular of the lines p1 + t d1 and p2 + s d2 (d unit); None if parallel."""
    n = np.cross(d1, d2)
    nn = float(n @ n)
    if nn < 1e-10:
        return None
    w = p2 - p1
    t = float(np.cross(w, d2) @ n) / nn
    s = float(np.cross(w, d1) @ n) / nn
    return 0.5 * ((p1 + t * d1) + (p2 + s * d2))


def distance_to_line(x: np.ndarray, p: np.ndarray, d: np.ndarray) -> float:
    """Distance [m] of the point x from the line p + t d (d unit)."""
    w = x - p
    return float(np.linalg.norm(w - d * float(w @ d)))


def rotations(axis: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Rotation matrices (n, 3, 3) about the unit `axis` by each of `angles` [rad] (Rodrigues)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    s, c = np.sin(angles)[:, None, None], np.cos(angles)[:, None, None]
    return np.eye(3) + s * k + (1 - c) * (k @ k)


def wrap(angle: np.ndarray | float) -> np.ndarray | float:
    """Into (-pi, pi]."""
    return -((-np.asarray(angle) + math.pi) % (2 * math.pi) - math.pi)


def fit_range(lower: float, upper: float, reference: float, kind: str = "other") -> tuple[float, float, bool]:
    """(lower, upper, changed): the range [rad] made to fit the NLP, inside the original range.

    * "roll": clipped into (-MAX_ROLL, MAX_ROLL) first.
    * "pitch" (a root pitch; negative swings the limb forward in every limb, solvers.robots.model): a range wider
      than MAX_WIDTH keeps up to PITCH_EXTENSION of backward swing beyond the reference and gives the rest of
      the width to the forward swing (flexion), which postures need (a quadruped stance, a deep squat).
    * otherwise a range wider than MAX_WIDTH shrinks towards `reference` (clipped into the range) by one
      factor on both sides, keeping its asymmetry; "wide" (a proper Euler root's first and last angles) only
      beyond MAX_WIDE (2 pi minus the margin).
    """
    lo, hi = float(lower), float(upper)
    if kind == "roll":
        lo, hi = max(lo, -MAX_ROLL), min(hi, MAX_ROLL)
    limit = MAX_WIDE if kind == "wide" else MAX_WIDTH
    if hi - lo > limit:
        c = min(max(reference, lo), hi)
        if kind == "pitch":
            hi = min(hi, c + PITCH_EXTENSION)
            lo = max(lo, hi - MAX_WIDTH)
        else:
            k = limit / (hi - lo)
            lo, hi = c - (c - lo) * k, c + (hi - c) * k
    return lo, hi, (lo, hi) != (float(lower), float(upper))


def axis_role(axis: np.ndarray) -> tuple[str, int, float]:
    """(role, sign, tilt [deg]) of a joint axis in the torso frame: "roll" (along e1), "pitch" (e2) or "yaw"
    (e3), the sign of its component there, and its angle from that torso axis."""
    k = int(np.argmax(np.abs(axis)))
    role = ("roll", "pitch", "yaw")[k]
    sign = 1 if axis[k] > 0 else -1
    tilt = math.degrees(math.acos(min(1.0, abs(float(axis[k])))))
    return role, sign, tilt
