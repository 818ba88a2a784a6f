"""The task encoding pinned to hand-computed numbers, one task per family (the six canonical tasks).

Datasets and checkpoints store `ENCODING_VERSION`; a change of any number below changes what a stored network
was trained on. So a failure here means either a bug or a deliberate change; a deliberate change bumps
`mol_env.encoding.ENCODING_VERSION` together with these numbers.

Worked by hand from `solvers.canonical` (targets [m]) and the module docstring: the reference point is the mean
of the *contact* targets only (reach targets do not count), each target is stored as (P − reference) / H with
H = 0.95 m, a contact's Nz and Nx (sagittal x projected onto the surface), its μ, and 1 for a patch (feet).
"""

from __future__ import annotations

import numpy as np
import pytest

from mol_env.encoding import ENCODING_VERSION, OBS_SIZE, encode_task
from solvers import canonical_task

H = 0.95  # [m]
UP, X = (0.0, 0.0, 1.0), (1.0, 0.0, 0.0)
ZERO = (0.0, 0.0, 0.0)

# per task: the reference point [m] and per limb (mode, target − reference [m], normal, tangent, μ, patch)
EXPECTED: dict[str, tuple[tuple[float, float, float], dict[str, tuple]]] = {
    # contacts (-0.20, ∓0.09, 0), (0.25, ∓0.17, 0): mean x = (-0.40 + 0.50) / 4 = 0.025
    "quadruped_sym": (
        (0.025, 0.0, 0.0),
        {
            "rleg": ("contact", (-0.225, -0.09, 0.0), UP, X, 0.8, 1.0),
            "lleg": ("contact", (-0.225, 0.09, 0.0), UP, X, 0.8, 1.0),
            "rarm": ("contact", (0.225, -0.17, 0.0), UP, X, 0.8, 0.0),
            "larm": ("contact", (0.225, 0.17, 0.0), UP, X, 0.8, 0.0),
        },
    ),
    # x: (-0.25 - 0.12 + 0.30 + 0.18) / 4 = 0.0275, y: (-0.11 + 0.08 - 0.20 + 0.14) / 4 = -0.0225
    "quadruped_asym": (
        (0.0275, -0.0225, 0.0),
        {
            "rleg": ("contact", (-0.2775, -0.0875, 0.0), UP, X, 0.8, 1.0),
            "lleg": ("contact", (-0.1475, 0.1025, 0.0), UP, X, 0.8, 1.0),
            "rarm": ("contact", (0.2725, -0.1775, 0.0), UP, X, 0.8, 0.0),
            "larm": ("contact", (0.1525, 0.1625, 0.0), UP, X, 0.8, 0.0),
        },
    ),
    "standing": (
        ZERO,
        {
            "rleg": ("contact", (0.0, -0.073, 0.0), UP, X, 0.8, 1.0),
            "lleg": ("contact", (0.0, 0.073, 0.0), UP, X, 0.8, 1.0),
            "rarm": ("free",),
            "larm": ("free",),
        },
    ),
    # one contact: the reference is its own target, which is then 0
    "single_support": (
        (0.0, 0.073, 0.0),
        {
            "rleg": ("free",),
            "lleg": ("contact", ZERO, UP, X, 0.8, 1.0),
            "rarm": ("free",),
            "larm": ("free",),
        },
    ),
    # the reach (0.22, -0.10, 0.10) is not averaged in: the reference is the feet's mean, the origin
    "pick_object": (
        ZERO,
        {
            "rleg": ("contact", (0.0, -0.09, 0.0), UP, X, 0.8, 1.0),
            "lleg": ("contact", (0.0, 0.09, 0.0), UP, X, 0.8, 1.0),
            "rarm": ("reach", (0.22, -0.10, 0.10)),
            "larm": ("free",),
        },
    ),
    # x: (0 + 0.22 + 0.15 + 0.15) / 4 = 0.13, y: 0, z: (0 + 0.12 + 0.65 + 0.65) / 4 = 0.355; walls: Nz = ±y
    "stairs_walls": (
        (0.13, 0.0, 0.355),
        {
            "rleg": ("contact", (-0.13, -0.09, -0.355), UP, X, 0.8, 1.0),
            "lleg": ("contact", (0.09, 0.09, -0.235), UP, X, 0.8, 1.0),
            "rarm": ("contact", (0.02, -0.32, 0.295), (0.0, 1.0, 0.0), X, 0.8, 0.0),
            "larm": ("contact", (0.02, 0.32, 0.295), (0.0, -1.0, 0.0), X, 0.8, 0.0),
        },
    ),
}
MODE_ONE_HOT = {"free": (1.0, 0.0, 0.0), "reach": (0.0, 1.0, 0.0), "contact": (0.0, 0.0, 1.0)}


def _hand_vector(reference: tuple, limbs: dict[str, tuple]) -> np.ndarray:
    out: list[float] = []
    for name in ("rleg", "lleg", "rarm", "larm"):
        mode, *rest = limbs[name]
        block = [*MODE_ONE_HOT[mode]] + [0.0] * 11
        if mode != "free":
            block[3:6] = [v / H for v in rest[0]]
        if mode == "contact":
            normal, tangent, mu, patch = rest[1:]
            block[6:9], block[9:12], block[12], block[13] = list(normal), list(tangent), mu, patch
        out += block
    return np.array([*out, *(v / H for v in reference)])


def test_the_encoding_version_goes_with_these_numbers() -> None:
    assert ENCODING_VERSION == 1  # bump it, and the numbers below, when the encoding changes


@pytest.mark.parametrize("name", list(EXPECTED))
def test_each_family_encodes_to_the_hand_computed_numbers(name: str) -> None:
    expected = _hand_vector(*EXPECTED[name])
    assert expected.shape == (OBS_SIZE,)
    code = encode_task(canonical_task(name))
    np.testing.assert_allclose(code, expected, rtol=0, atol=2e-7)  # float32 of numbers below 1
