"""A limb's root joint in any of the six Tait–Bryan orders or the six proper Euler orders: the upper segment's
frame from its three angles and back, and which entries of that frame carry each angle (the NLP's joint limits
read them).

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
the numeric angles build the same expressions (the sign is applied once, as a negation).

A proper Euler order (a, b, a) (the Talos shoulder: yaw-roll-yaw) has B = R_a(α) R_b(β) R_a(γ); with (i, j, k)
the indices of a, b and the third axis, and ε the parity of (i, j, k):

    cos β = B[i, i]
    α = atan2(B[j, i], −ε B[k, i])      (both entries are sin β times sin α, cos α)
    γ = atan2(B[i, j], ε B[i, k])       (both entries are sin β times sin γ, cos γ)

for β ∈ (0, π); `RootConvention.branch` −1 takes β ∈ (−π, 0) instead (both pairs negated), the side of 0 the
limb's middle range lies on (a range across 0 or beyond ±π is refused, `solvers.robots.model.validate_robot`).
β = 0 (the limb along the torso axis a) is the singular configuration: only α + γ is defined there, and the
numeric angles give α = 0 and γ that turn; likewise β = ±π (the limb along −a: only α − γ is defined, α = 0 and
γ = −(α − γ)). The three angles of a proper order fill the three slots root_pitch, root_roll, root_yaw in
`order_keys`: the first and middle angles take their roles' slots, the last the slot of the role the order
leaves out (root_pitch of yaw-roll-yaw holds the last yaw, about the segment's own axis).

`RootConvention.reference` (None: the identity) is a constant frame N: the angles are then those of B Nᵀ (the
frame's turn from N, each entry a fixed combination of the columns of B, still bilinear). A limb read from a
URDF in a proper order takes N = its frame at the reference configuration, so that its angles are the URDF
joints' turns exactly (`solvers.robots.joints`). Angles [rad].
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from solvers.robots.geometry import rotations
from solvers.vectors import cross3

ROLES: tuple[str, str, str] = ("roll", "pitch", "yaw")  # the torso axes x (e1), y (e2), z (e3)
AXIS_INDEX = {"roll": 0, "pitch": 1, "yaw": 2}
DEFAULT_ORDER: tuple[str, str, str] = ("pitch", "roll", "yaw")  # coman()'s: B = Ry(pitch) Rx(roll) Rz(yaw)
TAIT_BRYAN_ORDERS: tuple[tuple[str, str, str], ...] = tuple(itertools.permutations(ROLES))  # type: ignore[arg-type]
PROPER_ORDERS: tuple[tuple[str, str, str], ...] = tuple((a, b, a) for a, b in itertools.permutations(ROLES, 2))
ROOT_ORDERS = TAIT_BRYAN_ORDERS + PROPER_ORDERS
COLUMN_SIGNS = (1, 1, -1)  # B's columns are z1, y1, -x1
SINGULAR_SIN = 1e-12  # |sin β| of a proper order below which B is read as one turn about its first axis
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
    """The entries that carry a root order's angles: `middle` holds sin of the middle angle (a proper order: its
    cos, `proper`); `first` and `last` are (S, C) pairs whose atan2 is the first and last angle (both scaled by
    cos of the middle angle; a proper order: by its sin, times the branch)."""

    order: tuple[str, str, str]
    middle: Entry
    first: tuple[Entry, Entry]
    last: tuple[Entry, Entry]
    proper: bool = False


@dataclass(frozen=True)
class RootConvention:
    """How a limb's root angles are read from its upper segment's frame B: the `order`, the `branch` of a proper
    order's middle angle (+1: β ∈ (0, π), −1: (−π, 0); 1 for a Tait–Bryan order) and the constant `reference`
    frame N (rows, None: the identity): the angles are those of B Nᵀ in `order`."""

    order: tuple[str, str, str] = DEFAULT_ORDER
    branch: int = 1
    reference: tuple[tuple[float, float, float], ...] | None = None


Convention = tuple[str, str, str] | RootConvention


def convention(order: Convention) -> RootConvention:
    """`order` as a `RootConvention` (a bare order: branch +1, no reference frame)."""
    return order if isinstance(order, RootConvention) else RootConvention(tuple(order))  # type: ignore[arg-type]


def is_tait_bryan(order: tuple[str, ...]) -> bool:
    return tuple(order) in TAIT_BRYAN_ORDERS


def is_proper(order: tuple[str, ...]) -> bool:
    """A proper Euler order (a, b, a), a ≠ b."""
    return tuple(order) in PROPER_ORDERS


def is_root_order(order: tuple[str, ...]) -> bool:
    return tuple(order) in ROOT_ORDERS


def order_keys(order: tuple[str, str, str]) -> tuple[str, str, str]:
    """The angle slots ("root_<role>") of the first, middle and last angle of `order` (a proper order's last
    angle takes the slot of the role it leaves out)."""
    a, b, c = order
    if a == c:
        (c,) = (r for r in ROLES if r not in (a, b))
    return (f"root_{a}", f"root_{b}", f"root_{c}")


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
    if is_proper(order):
        i, j = AXIS_INDEX[order[0]], AXIS_INDEX[order[1]]
        k = 3 - i - j
        eps = 1 if (j - i) % 3 == 1 else -1
        return OrderEntries(
            order=tuple(order),  # type: ignore[arg-type]
            middle=_entry(i, i, 1),
            first=(_entry(j, i, 1), _entry(k, i, -eps)),
            last=(_entry(i, j, 1), _entry(i, k, eps)),
            proper=True,
        )
    if not is_tait_bryan(order):
        raise ValueError(f"root order {order!r} is neither a Tait-Bryan nor a proper Euler order of {ROLES}")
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


def turned_vectors(conv: RootConvention, z1: Any, y1: Any, x1: Any) -> tuple[Any, Any, Any]:
    """(z1', y1', x1'): the vectors of B Nᵀ = (z1', y1', −x1') for the convention's reference frame N (numpy
    arrays or CasADi expressions, the last axis the vector's; the inputs themselves when N is the identity)."""
    if conv.reference is None:
        return z1, y1, x1
    N = conv.reference
    cols = (z1, y1, -x1)
    z, y, mx = (N[c][0] * cols[0] + N[c][1] * cols[1] + N[c][2] * cols[2] for c in range(3))
    return z, y, -mx


def _angles(val: Callable[[Entry], Any], conv: RootConvention, m: Any) -> dict[str, Any]:
    """The three angles from the entries' values `val` (numpy: `m` = np)."""
    ent = order_entries(conv.order)
    first, middle, last = order_keys(conv.order)
    s = conv.branch
    if not ent.proper:
        return {
            middle: m.arcsin(m.clip(val(ent.middle), -1.0, 1.0)),
            first: m.arctan2(val(ent.first[0]), val(ent.first[1])),
            last: m.arctan2(val(ent.last[0]), val(ent.last[1])),
        }
    S, C = s * val(ent.first[0]), s * val(ent.first[1])
    beta = s * m.arctan2(m.hypot(S, C), val(ent.middle))  # |sin β| = |(S, C)|: accurate near β = 0 too
    singular = m.hypot(S, C) < SINGULAR_SIN  # B = R_a(α + γ): α = 0, γ the whole turn
    i, j = AXIS_INDEX[conv.order[0]], AXIS_INDEX[conv.order[1]]
    k, eps = 3 - i - j, 1 if (j - i) % 3 == 1 else -1
    # B[:, j] = R_a(α ± γ) e_j: + at β = 0 (B = R_a(α + γ)), − at β = ±π (B = R_a(α − γ) R_b(π)); α = 0
    turn = m.arctan2(eps * val(_entry(k, j, 1)), val(_entry(j, j, 1)))
    turn = m.where(val(ent.middle) < 0.0, -turn, turn)
    return {
        middle: beta,
        first: m.where(singular, 0.0, m.arctan2(S, C)),
        last: m.where(singular, turn, m.arctan2(s * val(ent.last[0]), s * val(ent.last[1]))),
    }


def root_angles(
    torso_frame: np.ndarray, x1: np.ndarray, y1: np.ndarray, order: Convention = DEFAULT_ORDER
) -> dict[str, float]:
    """{"root_<role>": angle} [rad] of the upper segment's frame in `order` (an order or a `RootConvention`,
    `Limb.root`); `torso_frame` has rows e1, e2, e3, y1 ⟂ x1 is the middle-joint axis."""
    conv = convention(order)
    E = np.asarray(torso_frame, dtype=float)
    x1, y1 = np.asarray(x1, dtype=float), np.asarray(y1, dtype=float)
    v = turned_vectors(conv, cross3(x1, y1), y1, x1)
    return {k: float(a) for k, a in _angles(lambda e: _value(e, E, v), conv, np).items()}


def axis_rotation(role: str, angle: float) -> np.ndarray:
    """R_x, R_y or R_z (`role` roll, pitch, yaw) by `angle` [rad]."""
    return rotations(np.eye(3)[AXIS_INDEX[role]], np.array([angle]))[0]


def root_frame(angles: dict[str, float], order: Convention = DEFAULT_ORDER) -> np.ndarray:
    """B = R_a(α) R_b(β) R_c(γ) N: the upper segment's frame (columns z1, y1, -x1) in the torso frame."""
    conv = convention(order)
    a, b, c = (axis_rotation(r, angles[key]) for r, key in zip(conv.order, order_keys(conv.order), strict=True))
    B = a @ b @ c
    return B if conv.reference is None else B @ np.asarray(conv.reference, dtype=float)


def batch_root_angles(X1: np.ndarray, Y1: np.ndarray, order: Convention = DEFAULT_ORDER) -> dict[str, np.ndarray]:
    """`root_angles` of many upper segments at once (rows of X1, Y1, in the torso frame)."""
    conv = convention(order)
    Z1 = np.cross(X1, Y1)
    if conv.reference is not None:
        N = np.asarray(conv.reference, dtype=float)
        B = np.stack([Z1, Y1, -X1], axis=-1) @ N.T  # rows: B Nᵀ per segment
        Z1, Y1, X1 = B[..., 0], B[..., 1], -B[..., 2]
    v = (Z1, Y1, X1)
    return _angles(lambda e: e.sign * v[e.column][:, e.row], conv, np)
