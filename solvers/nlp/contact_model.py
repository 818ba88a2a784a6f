"""The contact model shared by every posture formulation: friction pyramid, CoP square and twist bound.

For a contact with surface frame [Nx, Ny, Nz] (Nz the outward normal), normal force fn = F·Nz and friction μ:

* friction (eq. 14): |F·Nx| ≤ k·μ·fn and |F·Ny| ≤ k·μ·fn, with k = `friction_factor` (1/√2 "inscribed",
  inside Coulomb's cone; 1 "paper", eq. 14 as written);
* CoP square (patch contacts): |T·Nx|, |T·Ny| ≤ `cop_half_width` · fn;
* twist (patch contacts): |T·Nz| ≤ `torsion_coefficient` (with the effective friction k·μ) · fn.
"""

from __future__ import annotations

import math
from typing import Literal

from solvers.robots.model import Limb

FrictionModel = Literal["inscribed", "paper"]
TORSION_FRACTION = 0.2


def friction_factor(friction: FrictionModel) -> float:
    """Each tangential axis is bounded by this × μ × fn: 1/√2 ("inscribed", inside Coulomb's cone) or 1
    ("paper", eq. 14 as written)."""
    return 1.0 / math.sqrt(2.0) if friction == "inscribed" else 1.0


def cop_half_width(limb: Limb) -> float:
    """Half-width [m] of the CoP square used for a patch: the square inscribed in the sole at any yaw."""
    return limb.patch_half_width / math.sqrt(2.0)


def torsion_coefficient(limb: Limb, friction: float) -> float:
    """Bound [m] on |T·Nz| / fn for a patch with (effective) friction `friction`.

    A flat square sole of half-width w under uniform pressure resists a twist of about 0.77·μ·w·fn; the
    pressure may sit at the CoP bound and share the friction budget with the tangential force, so we allow only
    `TORSION_FRACTION` of μ times the CoP half-width — a conservative bound, there so that one patch contact
    can balance the vertical moment on a tilted surface.
    """
    return TORSION_FRACTION * friction * cop_half_width(limb)
