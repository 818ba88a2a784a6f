"""The contact model's constants pinned to hand-computed numbers.

coman's sole has half-width w = 0.05 m: the CoP square inscribed in it at any yaw has half-width
w / √2 = 0.0353553 m, and the twist bound with μ = 0.8 is 0.2 · 0.8 · 0.0353553 = 0.00565685 m.
"""

from __future__ import annotations

import math

import pytest

from solvers import coman
from solvers.nlp.contact_model import TORSION_FRACTION, cop_half_width, friction_factor, torsion_coefficient


def test_friction_factors() -> None:
    assert friction_factor("inscribed") == pytest.approx(0.70710678, abs=1e-8)
    assert friction_factor("paper") == 1.0


def test_cop_square_and_twist_bound_of_coman_sole() -> None:
    foot = coman().limbs["rleg"]
    assert foot.patch_half_width == 0.05
    assert cop_half_width(foot) == pytest.approx(0.0353553, abs=1e-7)
    assert TORSION_FRACTION == 0.2
    assert torsion_coefficient(foot, 0.8) == pytest.approx(0.00565685, abs=1e-8)
    assert torsion_coefficient(foot, 0.4) == pytest.approx(0.00282843, abs=1e-8)  # linear in μ
    assert math.isclose(torsion_coefficient(foot, 0.0), 0.0)
