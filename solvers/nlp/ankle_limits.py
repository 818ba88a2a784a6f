"""A flat sole's ankle reach (`Limb.ankle`, an `AnkleReach`) in the joint-limited stage.

A sole flat on its surface has the surface's normal n as its own. With the lower segment's direction x2 (knee to
ankle) and the knee axis y1, the shank's frame is (u, y1, w) = (x2 × y1, y1, −x2), and the ankle's (u', y', w')
is a fixed rotation of it (`AnkleReach.axes`: y' the ankle's pitch axis, u' its roll axis at the reference). An
ankle that pitches about y' and then rolls about the foot's forward axis turns that frame onto the sole's, and n
reads, in it,

    n·u' = cos(roll) sin(pitch),   n·y' = −sin(roll),   n·w' = cos(roll) cos(pitch).

So the roll's range bounds −n·y' between the sines of its ends, and the pitch's is a half-plane pair on
(n·u', n·w'), both scaled by cos(roll) > 0 (`angle_sector`): bilinear in the variables x2, y1 (n is a
parameter). `solvers.robots.ankles` reads the axes and the ranges from the robot's own file.
"""

from __future__ import annotations

import math

import casadi as ca

from solvers.nlp.angles import angle_sector
from solvers.nlp.statics_terms import Constraints
from solvers.robots.model import AnkleReach, Limb


def ankle_expressions(ankle: AnkleReach, normal: ca.SX, x2: ca.SX, y1: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """(n·u', n·w', −n·y'): cos(roll)·sin(pitch), cos(roll)·cos(pitch) and sin(roll) of a flat sole on the
    surface of unit normal `normal` (the module docstring)."""
    shank = (ca.dot(normal, ca.cross(x2, y1)), ca.dot(normal, y1), -ca.dot(normal, x2))  # n·u, n·y1, n·w

    def along(row: tuple[float, float, float]) -> ca.SX:
        return sum((float(c) * d for c, d in zip(row, shank, strict=True) if c != 0.0), ca.SX(0))

    u, y, w = ankle.axes
    return along(u), along(w), -along(y)


def add_ankle_limits(G: Constraints, limb: Limb, normal: ca.SX, x2: ca.SX, y1: ca.SX) -> None:
    """The rows `<limb>.ankle_pitch` (two, ≥ 0) and `<limb>.ankle_roll` (one, between the sines of its range) of a
    foot in a patch contact on the surface of unit normal `normal`; nothing for a limb without an ankle reach."""
    ankle = limb.ankle
    if ankle is None:
        return
    s_pitch, c_pitch, s_roll = ankle_expressions(ankle, normal, x2, y1)
    G.geq(f"{limb.name}.ankle_pitch", angle_sector(s_pitch, c_pitch, ankle.pitch.lower, ankle.pitch.upper))
    G.between(f"{limb.name}.ankle_roll", s_roll, math.sin(ankle.roll.lower), math.sin(ankle.roll.upper))
