"""Angle ranges as smooth constraints: an angle of a 2-D direction (S, C) (its sine and cosine times one positive
scale) inside [lo, hi] is two half-plane rows, with no atan2 in the NLP (the joint limits of the vector model,
`solvers.vector.nlp`, and a flat sole's ankle, `solvers.nlp.ankle_limits`)."""

from __future__ import annotations

import math

import casadi as ca


def angle_sector(S: ca.SX, C: ca.SX, lo: float, hi: float) -> ca.SX:
    """Two expressions ≥ 0 that hold iff atan2(S, C) ∈ [lo, hi] (for hi - lo < π, C and S scaled alike) [rad]."""
    return ca.vertcat(S * math.cos(lo) - C * math.sin(lo), C * math.sin(hi) - S * math.cos(hi))
