"""A foot's support polygon for the CoP (`Limb.sole_polygon`) in the joint-limited stage.

A flat sole's forward axis f lies in the surface and across the ankle's pitch axis y′ (a fixed combination of the
shank's frame, `AnkleReach.axes`): f̃ = y′ × n, with |f̃| = cos(roll) > 0, and its left axis l̃ = n × f̃. The contact
wrench's moment M about the contact point puts the CoP at c = (−M·l, M·f) / fn in the foot's (forward, left)
coordinates. Each counter-clockwise edge of the polygon (from p along the unit t) keeps c on its left:
t × (c − p) ≥ 0, here multiplied by fn·cos(roll) ≥ 0:

    t_x (M·f̃) + t_y (M·l̃) + fn |f̃| (t_y p_x − t_x p_y) ≥ 0,

smooth in the variables (M, fn, x2, y1; n is a parameter) wherever the roll stays inside ±90°. These rows replace
the CoP square inscribed at any yaw (`solvers.nlp.contact_model`) of that stage; the twist bound is kept.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from solvers.nlp.statics_terms import Constraints
from solvers.robots.ankles import sole_axes
from solvers.robots.model import Limb


def foot_axes(limb: Limb, normal: ca.SX, x2: ca.SX, y1: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """(f̃, l̃, cos(roll)) of a flat sole on the surface of unit normal `normal`: the foot's forward and left axes,
    each of length cos(roll) (the module docstring)."""
    assert limb.ankle is not None
    a = limb.ankle.axes[1]  # the pitch axis y' in the shank's (x2 × y1, y1, −x2)
    pitch_axis = float(a[0]) * ca.cross(x2, y1) + float(a[1]) * y1 - float(a[2]) * x2
    f = ca.cross(pitch_axis, normal)
    return f, ca.cross(normal, f), ca.sqrt(ca.dot(f, f))


def polygon_edges(limb: Limb, height: float) -> list[tuple[float, float, float]]:
    """Per counter-clockwise edge of `limb.sole_polygon`: (t_x, t_y, t_y p_x − t_x p_y / height), the unit edge
    direction and its signed offset normalised by the body length `height` [m]."""
    assert limb.sole_polygon is not None
    pts = np.asarray(limb.sole_polygon, dtype=float) / height
    out = []
    for p, q in zip(pts, np.roll(pts, -1, axis=0), strict=True):
        t = (q - p) / np.linalg.norm(q - p)
        out.append((float(t[0]), float(t[1]), float(t[1] * p[0] - t[0] * p[1])))
    return out


def add_sole_polygon(
    G: Constraints, limb: Limb, height: float, normal: ca.SX, x2: ca.SX, y1: ca.SX, moment: ca.SX, fn: ca.SX
) -> None:
    """The rows `<limb>.cop_polygon` (one per edge, ≥ 0) of a foot in a patch contact, `moment` its contact
    moment about the contact point and `fn` its normal force (both normalised)."""
    f, left, cos_roll = foot_axes(limb, normal, x2, y1)
    along_f, along_l = ca.dot(moment, f), ca.dot(moment, left)
    rows = [tx * along_f + ty * along_l + fn * cos_roll * off for tx, ty, off in polygon_edges(limb, height)]
    G.geq(f"{limb.name}.cop_polygon", ca.vertcat(*rows))


def polygon_on_surface(limb: Limb, surface_frame: np.ndarray, x2: np.ndarray, y1: np.ndarray) -> np.ndarray:
    """The vertices of `limb.sole_polygon` (k, 2) [m] in the surface frame's (Nx, Ny) coordinates around the
    contact point, for a flat sole below a shank of direction `x2` and knee axis `y1` (world frame): where the
    CoP rows of this module put the polygon."""
    assert limb.ankle is not None and limb.sole_polygon is not None
    nx, ny, nz = np.asarray(surface_frame, dtype=float)
    forward, left = sole_axes(limb.ankle.axes, nz, x2, y1)
    pts = np.asarray(limb.sole_polygon, dtype=float)
    world = pts[:, :1] * forward + pts[:, 1:] * left
    return np.column_stack([world @ nx, world @ ny])
