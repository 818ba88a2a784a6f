"""Angle ranges as smooth constraints: an angle of a 2-D direction (S, C) (its sine and cosine times one positive
scale) inside [lo, hi] is two half-plane rows, with no atan2 in the NLP (the joint limits of the vector model,
`solvers.vector.nlp`, and a flat sole's ankle, `solvers.nlp.ankle_limits`); a range of width π or more is one
smooth row instead (`wide_sector`)."""

from __future__ import annotations

import math

import casadi as ca


def angle_sector(S: ca.SX, C: ca.SX, lo: float, hi: float) -> ca.SX:
    """Two expressions ≥ 0 that hold iff atan2(S, C) ∈ [lo, hi] (for hi - lo < π, C and S scaled alike) [rad]."""
    return ca.vertcat(S * math.cos(lo) - C * math.sin(lo), C * math.sin(hi) - S * math.cos(hi))


WIDE_SECTOR_EPS = 1e-3  # the scale r = |(S, C)| as sqrt(S² + C² + ε²) − ε: smooth at r = 0 [-]


def wide_sector(S: ca.SX, C: ca.SX, lo: float, hi: float) -> ca.SX:
    """One expression ≥ 0 for atan2(S, C) ∈ [lo, hi] when π ≤ hi - lo < 2π (the complement of a narrow sector is
    no intersection of half-planes): with m the range's middle, u = r cos(angle − m) = C cos m + S sin m and
    k = −cos((hi − lo) / 2) ≥ 0, the angle is in range iff u + k r ≥ 0, r = |(S, C)| (S, C scaled by one r ≥ 0:
    a proper Euler root's sin β, `solvers.vector.nlp`). r is smoothed to sqrt(S² + C² + ε²) − ε (WIDE_SECTOR_EPS;
    ≤ r by at most ε, so the row is conservative: each bound moves inwards by at most |cot w| ε / r rad, w = (hi − lo)
    / 2 the half-width (k / sin w to first order; 1.2 ε / r for the Talos arm_3's ±2.44, growing without bound as
    the range nears 2π), and 0 ≥ 0 at r = 0, the singular frame) [rad]."""
    m, k = 0.5 * (lo + hi), -math.cos(0.5 * (hi - lo))
    r = ca.sqrt(S * S + C * C + WIDE_SECTOR_EPS**2) - WIDE_SECTOR_EPS
    return C * math.cos(m) + S * math.sin(m) + k * r
