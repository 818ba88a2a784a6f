"""A solution in a fixed, layout-free form: per limb and for the torso, every variable and multiplier block the
posture NLP can have, in one universal order; and the maps to and from any structure's NLP layout.

    lw = to_limbwise(layout, x, lam_g, lam_x)        # layout: `solvers.ipopt.nlp_layout(nlp)` or a PostureNLP
    x0, lam_g0, lam_x0 = from_limbwise(layout, lw)   # the same numbers where the layout has the entry

The universal blocks (`UNIVERSAL`, normalised NLP units: lengths / H, forces / M g, torques / M g H):

* torso, variables (x and their bound multipliers lam_x): b, e1, e2, e3 (3 each); constraints (multipliers
  lam_g): torso.unit, torso.handed, static.force, static.moment (3 each);
* each limb (rleg, lleg, rarm, larm), variables: x1, x2 (segment directions), F (force, world), T (torque,
  surface frame), t1, t2 (joint moments), y1, z1 (joint-limit axes), 3 each; constraints: unit (2), task (3),
  friction (5), cop (4), torsion (2), in_front (1), t2, t1 (3 each), torque_limit (2), frame, frame_z (3 each),
  root_roll (1), root_pitch, root_yaw, middle (2 each).

A layout's block fills the universal block of its name from its first entry on (static.moment has 2 rows when
the only contact is one point). Every universal entry has a mask: True where the layout had it. Entries a
layout lacks (`from_limbwise` reads them as defaults, `DEFAULT_VECTORS`):

* a free limb has no wrench (F, T) nor task/contact constraints; a hand has no T, cop or torsion; a stage
  without joint limits has no y1, z1 nor limit constraints: their values are 0 and masked out;
* mapped into a layout that has a block the representation lacks, a unit-vector block starts at its default
  direction (torso upright facing +x, segments hanging, y1 = +y, z1 = x1 × y1), any other variable at 0 and
  every multiplier at 0 (IPOPT then treats that constraint as inactive at the start).

A layout with a variable block outside this vocabulary (e.g. the joint-space model's q) cannot be mapped:
`GuessUnavailableError`. A constraint block outside it gets multipliers 0.

Translation (`to_task_frame` / `from_task_frame`): the network predicts in the frame of the task's reference
point r (normalised d = r / H): b − d, and the force-balance multipliers lam_F − d × lam_M. Translating a task and
its optimum by d leaves every other entry unchanged and turns (lam_F, lam_M) into (lam_F + d × lam_M, lam_M):
the moment constraint gains d × (the force constraint).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from solvers.errors import GuessUnavailableError
from solvers.nlp.layout import BlockLayout
from solvers.robots.model import LIMB_NAMES

TORSO_VARIABLES: tuple[tuple[str, int], ...] = (("b", 3), ("e1", 3), ("e2", 3), ("e3", 3))
LIMB_VARIABLES: tuple[tuple[str, int], ...] = (
    *(("x1", 3), ("x2", 3), ("F", 3), ("T", 3)),
    *(("t1", 3), ("t2", 3), ("y1", 3), ("z1", 3)),
)
TORSO_CONSTRAINTS: tuple[tuple[str, int], ...] = (
    *(("torso.unit", 3), ("torso.handed", 3), ("static.force", 3), ("static.moment", 3)),
)
LIMB_CONSTRAINTS: tuple[tuple[str, int], ...] = (
    *(("unit", 2), ("task", 3), ("friction", 5), ("cop", 4), ("torsion", 2), ("in_front", 1)),
    *(("t2", 3), ("t1", 3), ("torque_limit", 2), ("frame", 3), ("frame_z", 3)),
    *(("root_roll", 1), ("root_pitch", 2), ("root_yaw", 2), ("middle", 2)),
)
# default directions of the unit-vector blocks (z1 is recomputed as x1 × y1 by the projection)
DEFAULT_VECTORS: dict[str, tuple[float, float, float]] = {
    "e1": (1.0, 0.0, 0.0),
    "e2": (0.0, 1.0, 0.0),
    "e3": (0.0, 0.0, 1.0),
    "x1": (0.0, 0.0, -1.0),
    "x2": (0.0, 0.0, -1.0),
    "y1": (0.0, 1.0, 0.0),
    "z1": (1.0, 0.0, 0.0),
}


def _universal(torso: tuple[tuple[str, int], ...], limb: tuple[tuple[str, int], ...]) -> BlockLayout:
    out = BlockLayout()
    for name, n in torso:
        out.add(name, n)
    for limb_name in LIMB_NAMES:
        for name, n in limb:
            out.add(f"{limb_name}.{name}", n)
    return out


@dataclass(frozen=True)
class UniversalLayout:
    """The fixed blocks of the representation: `variables` (for x and lam_x) and `constraints` (lam_g)."""

    variables: BlockLayout
    constraints: BlockLayout

    @property
    def n_x(self) -> int:
        return self.variables.size

    @property
    def n_g(self) -> int:
        return self.constraints.size

    def to_dict(self) -> dict[str, dict[str, list[int]]]:
        return {"variables": self.variables.to_dict(), "constraints": self.constraints.to_dict()}


UNIVERSAL = UniversalLayout(
    _universal(TORSO_VARIABLES, LIMB_VARIABLES), _universal(TORSO_CONSTRAINTS, LIMB_CONSTRAINTS)
)


@dataclass(frozen=True)
class Limbwise:
    """A solution (or a batch of them: leading dimension n) in the universal blocks.

    Attributes:
        x, lam_x: (…, UNIVERSAL.n_x) the variables and their bound multipliers.
        lam_g: (…, UNIVERSAL.n_g) the constraint multipliers.
        x_mask, g_mask: (…, n_x) and (…, n_g) bool, True where the source layout had the entry.
    """

    x: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray
    x_mask: np.ndarray
    g_mask: np.ndarray


def layout_dict(layout: Any) -> Mapping[str, Mapping[str, Any]]:
    """The `nlp_layout` form ({"variables": {name: [start, stop]}, "constraints": ...}) of a PostureNLP or a dict."""
    if isinstance(layout, Mapping):
        return layout
    from solvers.ipopt import nlp_layout

    return nlp_layout(layout)


@dataclass(frozen=True)
class LayoutMap:
    """Index maps between one NLP layout and `UNIVERSAL`: entries src_* of the layout's vectors are entries
    dst_* of the universal ones. `x_default` is the layout's vector of defaults (module docstring)."""

    n_x: int
    n_g: int
    src_x: np.ndarray
    dst_x: np.ndarray
    src_g: np.ndarray
    dst_g: np.ndarray
    x_default: np.ndarray


_MAPS: dict[str, LayoutMap] = {}


def layout_map(layout: Any) -> LayoutMap:
    """The `LayoutMap` of `layout` (cached by its content, and for an NLP also on the NLP itself: its blocks do
    not change after the build); `GuessUnavailableError` for a variable block outside the universal vocabulary."""
    own = getattr(layout, "__dict__", None) if not isinstance(layout, Mapping) else None
    if own is not None and "_limbwise_map" in own:
        return own["_limbwise_map"]
    d = layout_dict(layout)
    key = repr(sorted((k, sorted((n, tuple(v)) for n, v in d[k].items())) for k in ("variables", "constraints")))
    if key not in _MAPS:
        _MAPS[key] = _build_map(d)
    if own is not None:
        own["_limbwise_map"] = _MAPS[key]
    return _MAPS[key]


def _build_map(d: Mapping[str, Mapping[str, Any]]) -> LayoutMap:
    n_x = max((int(b) for _, b in d["variables"].values()), default=0)
    n_g = max((int(b) for _, b in d["constraints"].values()), default=0)
    x_default = np.zeros(n_x)
    src_x: list[int] = []
    dst_x: list[int] = []
    for name, (a, b) in d["variables"].items():
        if name not in UNIVERSAL.variables or b - a > _size(UNIVERSAL.variables, name):
            raise GuessUnavailableError(
                f"its layout has a variable block {name!r} of {b - a} entries that no limb or torso block of the "
                "general model holds (another formulation); use init='random'"
            )
        start = UNIVERSAL.variables[name].start
        src_x += range(a, b)
        dst_x += range(start, start + b - a)
        short = name.split(".")[-1]
        if short in DEFAULT_VECTORS:
            x_default[a:b] = DEFAULT_VECTORS[short]
    src_g: list[int] = []
    dst_g: list[int] = []
    for name, (a, b) in d["constraints"].items():
        if name in UNIVERSAL.constraints and b - a <= _size(UNIVERSAL.constraints, name):
            start = UNIVERSAL.constraints[name].start
            src_g += range(a, b)
            dst_g += range(start, start + b - a)
    return LayoutMap(n_x, n_g, *(np.array(v, dtype=np.int64) for v in (src_x, dst_x, src_g, dst_g)), x_default)


def _size(layout: BlockLayout, name: str) -> int:
    sl = layout[name]
    return sl.stop - sl.start


def to_limbwise(layout: Any, x: np.ndarray, lam_g: np.ndarray | None, lam_x: np.ndarray | None) -> Limbwise:
    """The universal form of `x` (…, n_x) and its multipliers (None: zeros) of `layout` (module docstring)."""
    m = layout_map(layout)
    x = np.asarray(x, dtype=float)
    lead = x.shape[:-1]
    if x.shape[-1] != m.n_x:
        raise ValueError(f"x of this layout has {m.n_x} entries, got {x.shape[-1]}")
    lam_g = np.zeros((*lead, m.n_g)) if lam_g is None else np.asarray(lam_g, dtype=float)
    lam_x = np.zeros((*lead, m.n_x)) if lam_x is None else np.asarray(lam_x, dtype=float)
    if lam_g.shape != (*lead, m.n_g) or lam_x.shape != x.shape:
        raise ValueError(f"multipliers of this layout have shapes {(*lead, m.n_g)} and {x.shape}")
    ux, ulx = np.zeros((*lead, UNIVERSAL.n_x)), np.zeros((*lead, UNIVERSAL.n_x))
    ug = np.zeros((*lead, UNIVERSAL.n_g))
    ux[..., m.dst_x], ulx[..., m.dst_x], ug[..., m.dst_g] = x[..., m.src_x], lam_x[..., m.src_x], lam_g[..., m.src_g]
    x_mask = np.zeros((*lead, UNIVERSAL.n_x), dtype=bool)
    g_mask = np.zeros((*lead, UNIVERSAL.n_g), dtype=bool)
    x_mask[..., m.dst_x], g_mask[..., m.dst_g] = True, True
    return Limbwise(ux, ulx, ug, x_mask, g_mask)


def from_limbwise(layout: Any, lw: Limbwise) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x0, lam_g0, lam_x0) of `layout` (…, n_x / n_g) from `lw`: its entries where its mask holds them, the
    defaults of the module docstring elsewhere."""
    m = layout_map(layout)
    lead = lw.x.shape[:-1]
    x0 = np.broadcast_to(m.x_default, (*lead, m.n_x)).copy()
    lam_x0, lam_g0 = np.zeros((*lead, m.n_x)), np.zeros((*lead, m.n_g))
    keep_x, keep_g = lw.x_mask[..., m.dst_x], lw.g_mask[..., m.dst_g]
    x0[..., m.src_x] = np.where(keep_x, lw.x[..., m.dst_x], x0[..., m.src_x])
    lam_x0[..., m.src_x] = np.where(keep_x, lw.lam_x[..., m.dst_x], 0.0)
    lam_g0[..., m.src_g] = np.where(keep_g, lw.lam_g[..., m.dst_g], 0.0)
    return x0, lam_g0, lam_x0


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.stack(
        [a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
         a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
         a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]],
        axis=-1,
    )  # fmt: skip


def _shift(lw: Limbwise, d: np.ndarray, sign: float) -> Limbwise:
    d = np.asarray(d, dtype=float)
    x, lam_g = lw.x.copy(), lw.lam_g.copy()
    b, fs, ms = UNIVERSAL.variables["b"], UNIVERSAL.constraints["static.force"], UNIVERSAL.constraints["static.moment"]
    x[..., b] += sign * d
    lam_g[..., fs] += sign * _cross(np.broadcast_to(d, lam_g[..., ms].shape), lam_g[..., ms])
    return Limbwise(x, lw.lam_x, lam_g, lw.x_mask, lw.g_mask)


def to_task_frame(lw: Limbwise, d: np.ndarray) -> Limbwise:
    """`lw` of a task whose reference point is d (normalised, (…, 3)) as if that point were the origin."""
    return _shift(lw, d, -1.0)


def from_task_frame(lw: Limbwise, d: np.ndarray) -> Limbwise:
    """The inverse of `to_task_frame`."""
    return _shift(lw, d, 1.0)
