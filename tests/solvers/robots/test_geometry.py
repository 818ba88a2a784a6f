"""Range fitting and the line geometry of the URDF lumping (solvers.robots.geometry)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solvers.robots.geometry import (
    MAX_ROLL,
    MAX_WIDTH,
    PITCH_EXTENSION,
    closest_point_of_lines,
    fit_range,
    rotations,
)


def test_a_range_the_nlp_holds_is_kept():
    assert fit_range(-2.0, 0.5, 0.0, "pitch") == (-2.0, 0.5, False)
    assert fit_range(-0.5, 0.5, 0.0, "roll") == (-0.5, 0.5, False)


@pytest.mark.parametrize("kind", ["pitch", "roll", "other"])
@pytest.mark.parametrize(
    ("lo", "hi", "ref"), [(-2.53, 2.88, 0.08), (-3.0, 3.0, 0.0), (0.0, 3.1, 1.0), (-1.0, 2.9, 3.5)]
)
def test_fitted_ranges_fit_and_stay_inside(kind, lo, hi, ref):
    lo2, hi2, changed = fit_range(lo, hi, ref, kind)
    assert changed
    assert lo <= lo2 < hi2 <= hi
    assert hi2 - lo2 <= MAX_WIDTH + 1e-12
    if kind == "roll":
        assert lo2 >= -MAX_ROLL and hi2 <= MAX_ROLL


def test_a_wide_pitch_keeps_the_forward_swing():
    """The G1's hip pitch [-2.45, 2.96] rad (model convention, reference 0.08): flexion kept, extension cut."""
    lo, hi, _ = fit_range(-2.45, 2.96, 0.08, "pitch")
    assert (lo, hi) == pytest.approx((-2.45, 0.08 + PITCH_EXTENSION))
    lo, hi, _ = fit_range(-2.45, 2.96, 0.08, "other")  # shrunk towards the reference on both sides
    assert lo > -1.5 and hi > 1.5


def test_closest_point_of_crossing_and_skew_lines():
    x = closest_point_of_lines(np.zeros(3), np.array([1.0, 0, 0]), np.array([0.3, -1, 0]), np.array([0, 1.0, 0]))
    assert x == pytest.approx([0.3, 0, 0])
    skew = closest_point_of_lines(np.zeros(3), np.array([1.0, 0, 0]), np.array([0, 0, 0.02]), np.array([0, 1.0, 0]))
    assert skew == pytest.approx([0, 0, 0.01])
    assert closest_point_of_lines(np.zeros(3), np.array([1.0, 0, 0]), np.ones(3), np.array([1.0, 0, 0])) is None


def test_rotations_are_rodrigues():
    r = rotations(np.array([0.0, 1.0, 0.0]), np.array([math.pi / 2]))[0]
    assert r @ np.array([0.0, 0.0, -1.0]) == pytest.approx([-1.0, 0.0, 0.0])  # +pitch swings a limb backward
