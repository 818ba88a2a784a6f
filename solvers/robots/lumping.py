"""Lumping the real links into the model's segments: mass, CoM ratio and inertia of a segment, and what the
lumping loses. Inputs are pinocchio spatial inertias (mass, `lever` = CoM, `inertia` about the CoM) in the torso
frame. Units: [m], [kg], [kg·m²]."""

from __future__ import annotations

from typing import Any

import numpy as np

from solvers.errors import InvalidRobotError
from solvers.robots.model import Segment, Torso


def lump_segment(inertia: Any, start: np.ndarray, end: np.ndarray) -> tuple[Segment, dict[str, float]]:
    """The lumped segment from `start` to `end` and what it loses: the CoM's distance from the segment line as
    a fraction of its length, the spread of the two inertias across the segment, a clipped CoM ratio."""
    axis = end - start
    length = float(np.linalg.norm(axis))
    d = axis / length
    mass = float(inertia.mass)
    if mass <= 0:
        raise InvalidRobotError(f"a segment from {start.round(3)} to {end.round(3)} has no mass")
    rel = inertia.lever - start
    along = float(rel @ d)
    off = float(np.linalg.norm(rel - d * along))
    ratio = along / length
    inertia_c = np.asarray(inertia.inertia)
    basis = np.linalg.svd(np.eye(3) - np.outer(d, d))[0][:, :2]
    across = np.linalg.eigvalsh(basis.T @ inertia_c @ basis)
    i_perp = float(across.mean())
    fid = {
        "length_m": length,
        "mass_kg": mass,
        "com_ratio": ratio,
        "com_off_axis": off / length,
        "inertia_spread": float((across[1] - across[0]) / (2 * i_perp)) if i_perp > 0 else 0.0,
        "com_ratio_clipped": float(not 0.0 <= ratio <= 1.0),
    }
    return Segment(length=length, mass=mass, com_ratio=min(max(ratio, 0.0), 1.0), inertia=max(i_perp, 1e-6)), fid


def lump_torso(inertia: Any, base: np.ndarray) -> tuple[Torso, dict[str, float]]:
    matrix = np.asarray(inertia.inertia)
    diag = np.diag(matrix)
    off = np.abs(matrix - np.diag(diag)).max()
    com = inertia.lever - base
    torso = Torso(
        mass=float(inertia.mass),
        inertia=(float(diag[0]), float(diag[1]), float(diag[2])),
        com_offset=(float(com[0]), float(com[1]), float(com[2])),
    )
    return torso, {"mass_kg": float(inertia.mass), "inertia_off_diagonal": float(off / diag.min())}
