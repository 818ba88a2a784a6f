"""The task encoding pinned to hand-computed numbers, one task per family (the six canonical tasks).

Datasets and checkpoints store `ENCODING_VERSION`; a change of any number below changes what a stored network
was trained on. So a failure here means either a bug or a deliberate change; a deliberate change bumps
`mol_env.encoding.ENCODING_VERSION` together with these numbers.

Worked by hand from `solvers.tasks.canonical` (targets [m]) and the module docstring: the reference point is the mean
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


def test_the_layout_names_every_block_in_order() -> None:
    from mol_env.encoding import OBSERVATION_LAYOUT, layout_table

    names = [name for name, _, _ in OBSERVATION_LAYOUT]
    blocks = ("mode", "target", "normal", "tangent", "friction", "patch")
    assert names == [f"{limb}.{b}" for limb in ("rleg", "lleg", "rarm", "larm") for b in blocks] + ["reference"]
    sizes = [sl.stop - sl.start for _, sl, _ in OBSERVATION_LAYOUT]
    assert sizes == [3, 3, 3, 3, 1, 1] * 4 + [3] and OBSERVATION_LAYOUT[-1][1] == slice(56, 59)
    assert OBSERVATION_LAYOUT[-1][2] == "reference point / H (world)"
    assert layout_table().splitlines() == [
        "| block | size | content |",
        "|---|---|---|",
        "| `<limb>.mode` | 3 | one-hot: free, reach, contact |",
        "| `<limb>.target` | 3 | (P − reference) / H |",
        "| `<limb>.normal` | 3 | Nz, the outward surface normal (world) |",
        '| `<limb>.tangent` | 3 | Nx, the sagittal ("toe") direction on the surface (world) |',
        "| `<limb>.friction` | 1 | μ |",
        "| `<limb>.patch` | 1 | 1 for a patch contact (a sole), else 0 |",
        "| `reference` | 3 | reference point / H (world) |",
    ]


def test_the_layout_built_again_is_the_one_built_at_import() -> None:
    """`_layout` runs once at import (OBSERVATION_LAYOUT); built again inside a test it gives the same blocks,
    slices and texts, so a change of it is seen by a test that runs it, not only by the import."""
    from mol_env.encoding import OBSERVATION_LAYOUT, _layout

    again = _layout()
    assert again == OBSERVATION_LAYOUT and len(again) == 25
    assert again[-1] == ("reference", slice(56, 59), "reference point / H (world)")
    assert again[0] == ("rleg.mode", slice(0, 3), "one-hot: free, reach, contact")


def test_decoding_is_exact_in_float64_and_keeps_the_name() -> None:
    """decode(v): P = reference·H + target·H, computed in float64 from the float32 code."""
    from mol_env.encoding import decode_task

    code = encode_task(canonical_task("stairs_walls"))
    back = decode_task(code)
    assert back.name == "decoded" and decode_task(code, name="mine").name == "mine"
    v = code.astype(np.float64)
    ref = v[56:59] * H
    for i, limb in enumerate(("rleg", "lleg", "rarm", "larm")):
        expected = ref + v[14 * i + 3 : 14 * i + 6] * H
        assert np.array_equal(back.limbs[limb].point, expected), limb
    assert np.array_equal(decode_task(code.reshape(1, -1)).limbs["rleg"].point, back.limbs["rleg"].point)


OUTSIDE = (
    r"^task 'standing' encodes outside ±0.99 \(contacts more than 1.0 m from the world origin, or friction above "
    r"it\); translate the task towards the origin$"
)


def test_decoding_thresholds_and_errors() -> None:
    """A contact's normal must have norm ≥ 0.5 (exactly 0.5 is still a normal); patch > 0.5 means a sole."""
    from mol_env.encoding import bounded_encoding, decode_task
    from solvers import InvalidTaskError

    code = encode_task(canonical_task("standing")).astype(np.float64)
    code[6:9] = (0.0, 0.0, 0.5)  # rleg.normal, half length: re-normalised
    code[13] = 0.5  # rleg.patch exactly at the threshold: a point contact
    back = decode_task(code)
    assert back.limbs["rleg"].frame[2] == pytest.approx((0.0, 0.0, 1.0))
    assert back.limbs["rleg"].contact_type == "point" and back.limbs["lleg"].contact_type == "patch"
    code[6:9] = (0.0, 0.0, 0.499)
    with pytest.raises(InvalidTaskError, match=r"^limb 'rleg': an encoded contact needs a unit normal$") as err:
        decode_task(code)
    assert err.value.limb == "rleg"
    with pytest.raises(InvalidTaskError, match=r"^an encoded task has 59 numbers, got shape \(3, 2\)$"):
        decode_task(np.zeros((3, 2)))
    with pytest.raises(InvalidTaskError, match=r"^an encoded task must be finite \(it has NaN or inf\)$"):
        decode_task(np.full(59, np.inf))
    with pytest.raises(InvalidTaskError, match=r"^encode_task needs a solvers\.Task, got dict$"):
        encode_task({"name": "x"})
    # bounded: within ±bound passes unchanged; beyond it, refused with the distance in metres (bound · H)
    task = canonical_task("standing")
    assert np.array_equal(bounded_encoding(task, 1.0), encode_task(task))  # the unit normals: the largest entries
    with pytest.raises(
        InvalidTaskError,
        match=OUTSIDE,
    ) as e:
        bounded_encoding(task, 0.99, height=1.0)
    assert "friction above it); translate the task towards the origin" in str(e.value)
    assert np.array_equal(bounded_encoding(task, 1.0, height=1.0), encode_task(task, height=1.0))
    assert not np.array_equal(encode_task(task, height=1.0), encode_task(task))  # H divides the targets
    with pytest.raises(InvalidTaskError, match=r"more than 2\.4 m from the world origin"):
        bounded_encoding(task, 0.99, height=2.4)
