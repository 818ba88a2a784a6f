"""A limb's root joint in any of the six Tait–Bryan orders: the upper segment's frame from its three angles and
back, and which entries of that frame carry each angle (the NLP's joint limits read them).

The upper segment's frame B = (z1, y1, -x1) (columns, in the torso frame; `solvers.robots.model`) is

    B = R_a(α) · R_b(β) · R_c(γ)

for the limb's root order (a, b, c), a permutation of the torso axes roll (x, e1), pitch (y, e2) and yaw
(z, e3): a turns about the torso's own axis, c about the upper segment's (a URDF chain of three revolute joints
whose axes at the reference are the torso axes a, b, c, proximal first). `coman()`'s order is pitch-roll-yaw:
B = Ry(pitch) Rx(roll) Rz(yaw). With (i, j, k) the axis indices of (a, b, c) and ε = +1 when (i, j, k) is a
cyclic permutation of (0, 1, 2), −1 otherwise, and β ∈ (−π/2, π/2) so that cos β > 0:

    sin β = ε B[i, k]
    α = atan2(−ε B[j, k], B[k, k])      (both entries are cos β times sin α, cos α)
    γ = atan2(−ε B[i, j], B[i, i])      (both entries are cos β times sin γ, cos γ)

Each entry B[r, c] = e_r · b_c is a dot product of a torso axis and a limb-frame vector: bilinear in the vector
NLP's variables. An `Entry` names one as sign · (e_row · v_column) with v = (z1, y1, x1), so that the NLP and
the numeric angles build the same expressions (the sign is applied once, as a negation). Angles [rad].
"""

from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass

import numpy as np

from solvers.robots.geometry import rotations
from solvers.vectors import cross3

ROLES: tuple[str, str, str] = ("roll", "pitch", "yaw")  # the torso axes x (e1), y (e2), z (e3)
AXIS_INDEX = {"roll": 0, "pitch": 1, "yaw": 2}
DEFAULT_ORDER: tuple[str, str, str] = ("pitch", "roll", "yaw")  # coman()'s: B = Ry(pitch) Rx(roll) Rz(yaw)
TAIT_BRYAN_ORDERS: tuple[tuple[str, str, str], ...] = tuple(itertools.permutations(ROLES))  # type: ignore[arg-type]
COLUMN_SIGNS = (1, 1, -1)  # B's columns are z1, y1, -x1
SCIPY_AXES = {"roll": "X", "pitch": "Y", "yaw": "Z"}  # scipy's intrinsic sequence letters


@dataclass(frozen=True)
class Entry:
    """B[row, column] = sign · (e_row · v_column), v = (z1, y1, x1): row 0..2 a torso axis e1..e3, column 0..2
    the limb-frame vector z1, y1, x1."""

    row: int
    column: int
    sign: int


@dataclass(frozen=True)
class OrderEntries:
    """The entries that carry a root order's angles: `middle` holds sin of the middle angle; `first` and `last`
    are (S, C) pairs whose atan2 is the first and last angle (both scaled by cos of the middle angle)."""

    order: tuple[str, str, str]
    middle: Entry
    first: tuple[Entry, Entry]
    last: tuple[Entry, Entry]


def is_tait_bryan(order: tuple[str, ...]) -> bool:
    return tuple(order) in TAIT_BRYAN_ORDERS


def parity(order: tuple[str, str, str]) -> int:
    """ε: +1 when the order's axes (i, j, k) are a cyclic permutation of (x, y, z), −1 otherwise."""
    i, j, k = (AXIS_INDEX[r] for r in order)
    return 1 if (j - i) % 3 == 1 and (k - j) % 3 == 1 else -1


def _entry(row: int, column: int, sign: int) -> Entry:
    return Entry(row, column, sign * COLUMN_SIGNS[column])


def order_entries(order: tuple[str, str, str]) -> OrderEntries:
    """Which entries of B carry the angles of `order` (the module docstring's formulas; computed once per order)."""
    return _order_entries(tuple(order))


@functools.cache
def _order_entries(order: tuple[str, str, str]) -> OrderEntries:
    if not is_tait_bryan(order):
        raise ValueError(f"root order {order!r} is not a Tait-Bryan order (a permutation of {ROLES})")
    i, j, k = (AXIS_INDEX[r] for r in order)
    eps = parity(order)
    return OrderEntries(
        order=tuple(order),  # type: ignore[arg-type]
        middle=_entry(i, k, eps),
        first=(_entry(j, k, -eps), _entry(k, k, 1)),
        last=(_entry(i, j, -eps), _entry(i, i, 1)),
    )


def _value(entry: Entry, torso_frame: np.ndarray, limb_vectors: tuple[np.ndarray, np.ndarray, np.ndarray]) -> float:
    d = float(torso_frame[entry.row] @ limb_vectors[entry.column])
    return d if entry.sign > 0 else -d


def root_angles(
    torso_frame: np.ndarray, x1: np.ndarray, y1: np.ndarray, order: tuple[str, str, str] = DEFAULT_ORDER
) -> dict[str, float]:
    """{"root_<role>": angle} [rad] of the upper segment's frame in `order`; `torso_frame` has rows e1, e2, e3,
    y1 ⟂ x1 is the middle-joint axis."""
    E = np.asarray(torso_frame, dtype=float)
    v = (cross3(x1, y1), np.asarray(y1, dtype=float), np.asarray(x1, dtype=float))
    ent = order_entries(order)
    first, middle, last = order
    sin_middle = _value(ent.middle, E, v)
    return {
        f"root_{middle}": float(np.arcsin(np.clip(sin_middle, -1.0, 1.0))),
        f"root_{first}": float(np.arctan2(_value(ent.first[0], E, v), _value(ent.first[1], E, v))),
        f"root_{last}": float(np.arctan2(_value(ent.last[0], E, v), _value(ent.last[1], E, v))),
    }


def axis_rotation(role: str, angle: float) -> np.ndarray:
    """R_x, R_y or R_z (`role` roll, pitch, yaw) by `angle` [rad]."""
    return rotations(np.eye(3)[AXIS_INDEX[role]], np.array([angle]))[0]


def root_frame(angles: dict[str, float], order: tuple[str, str, str] = DEFAULT_ORDER) -> np.ndarray:
    """B = R_a(α) R_b(β) R_c(γ): the upper segment's frame (columns z1, y1, -x1) in the torso frame."""
    a, b, c = (axis_rotation(r, angles[f"root_{r}"]) for r in order)
    return a @ b @ c


def batch_root_angles(
    X1: np.ndarray, Y1: np.ndarray, order: tuple[str, str, str] = DEFAULT_ORDER
) -> dict[str, np.ndarray]:
    """`root_angles` of many upper segments at once (rows of X1, Y1, in the torso frame)."""
    v = (np.cross(X1, Y1), Y1, X1)
    ent = order_entries(order)

    def val(e: Entry) -> np.ndarray:
        return e.sign * v[e.column][:, e.row]

    first, middle, last = order
    return {
        f"root_{middle}": np.arcsin(np.clip(val(ent.middle), -1.0, 1.0)),
        f"root_{first}": np.arctan2(val(ent.first[0]), val(ent.first[1])),
        f"root_{last}": np.arctan2(val(ent.last[0]), val(ent.last[1])),
    }
