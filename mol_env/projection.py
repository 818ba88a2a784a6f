"""Make a solver vector a valid posture: unit vectors re-projected, the torso frame orthonormalised.

The one projection of the project: Posture-v0's step, the decoding of a WarmStart-v0 action
(`mol_env.guess.action_to_guess`) and the learned warm-starter's predictions (`training.guessers`) all use it.

    x = project_vector(raw, nlp.variables)      # raw: (n,) or (batch, n) normalised solver vectors

On the blocks of a stage's variable layout (`solvers.nlp.layout.BlockLayout`):

* `e1`, `e2`, `e3` (the torso frame): Gram–Schmidt on the predicted e1 and e2, then e3 = e1 × e2;
* `<limb>.x1`, `<limb>.x2` (segment directions): normalised;
* `<limb>.y1` (the knee/elbow axis of a joint-limited stage): made orthogonal to x1 and normalised, and
  `<limb>.z1` = x1 × y1 (the NLP's convention);
* every other block (base position, forces, torques) is kept as predicted.

A degenerate vector (norm < 1e-6) falls back to its default direction (upright torso, hanging segments, an axis
orthogonal to x1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solvers.nlp.layout import BlockLayout
from solvers.robots.model import LIMB_NAMES
from solvers.vectors import cross_rows

DEFAULT_E1 = np.array([1.0, 0.0, 0.0])  # the torso's default frame: upright, facing +x
DEFAULT_E2 = np.array([0.0, 1.0, 0.0])
HANGING = np.array([0.0, 0.0, -1.0])  # a segment's default direction
DEGENERATE = 1e-6


def unit_rows(v: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """Row-wise normalisation of (batch, 3) vectors; rows shorter than DEGENERATE become `fallback`."""
    norm = np.sqrt(np.einsum("ij,ij->i", v, v))[:, None]
    out = v / np.maximum(norm, DEGENERATE)
    bad = norm[:, 0] < DEGENERATE
    out[bad] = fallback
    return out


def orthogonal_unit_rows(v: np.ndarray, to: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """The part of each row of `v` orthogonal to the unit rows of `to`, normalised; where it is degenerate,
    `fallback` (or an axis) made orthogonal to `to` instead."""
    w = v - to * np.sum(v * to, axis=1, keepdims=True)
    bad = np.sqrt(np.einsum("ij,ij->i", w, w)) < DEGENERATE
    if np.any(bad):
        alt = np.where(np.abs(to[bad] @ fallback)[:, None] < 0.9, fallback, np.array([0.0, 0.0, 1.0]))
        w[bad] = alt - to[bad] * np.sum(alt * to[bad], axis=1, keepdims=True)
    return unit_rows(w, fallback)


@dataclass(frozen=True)
class _Blocks:
    """The column indices of a layout's projected blocks, stacked (one row of 3 per vector)."""

    e: tuple[np.ndarray, np.ndarray, np.ndarray | None] | None  # e1, e2, e3 (None without e3)
    segments: np.ndarray  # (n_segments, 3): every <limb>.x1, <limb>.x2
    axes: tuple[np.ndarray, np.ndarray, np.ndarray | None] | None  # y1 rows, their x1 rows, z1 rows (or None)


def _blocks(variables: BlockLayout) -> _Blocks:
    """`variables`' `_Blocks`, computed once per layout (`BlockLayout.memo`)."""
    return variables.memo("projection", _build_blocks)


def _build_blocks(variables: BlockLayout) -> _Blocks:
    cols = variables.rows
    e = None
    if "e1" in variables:
        e = (cols("e1"), cols("e2"), cols("e3") if "e3" in variables else None)
    segs = [cols(f"{n}.{seg}") for n in LIMB_NAMES for seg in ("x1", "x2") if f"{n}.{seg}" in variables]
    with_y = [n for n in LIMB_NAMES if f"{n}.y1" in variables]
    axes = None
    if with_y:
        z = [cols(f"{n}.z1") for n in with_y if f"{n}.z1" in variables]
        z_rows = np.stack(z) if len(z) == len(with_y) else None
        axes = (np.stack([cols(f"{n}.y1") for n in with_y]), np.stack([cols(f"{n}.x1") for n in with_y]), z_rows)
    return _Blocks(e, np.stack(segs) if segs else np.zeros((0, 3), dtype=int), axes)


def project_vector(x: np.ndarray, variables: BlockLayout) -> np.ndarray:
    """The projected copy of `x` ((n,) or (batch, n)) on `variables`' blocks (see the module docstring). Each
    kind of block is projected in one stacked call (every segment at once, every knee/elbow axis at once)."""
    x = np.array(x, dtype=float)
    flat = x.ndim == 1
    xb = x[None, :] if flat else x
    if xb.shape[1] != variables.size:
        raise ValueError(f"a vector of this layout has {variables.size} numbers, got {xb.shape[1]}")
    blocks = _blocks(variables)
    batch = xb.shape[0]
    if blocks.e is not None:
        c1, c2, c3 = blocks.e
        e1 = unit_rows(xb[:, c1], DEFAULT_E1)
        e2 = orthogonal_unit_rows(xb[:, c2], e1, DEFAULT_E2)
        xb[:, c1], xb[:, c2] = e1, e2
        if c3 is not None:
            xb[:, c3] = cross_rows(e1, e2)
    seg = blocks.segments
    if seg.size:
        xb[:, seg] = unit_rows(xb[:, seg].reshape(-1, 3), HANGING).reshape(batch, -1, 3)
    if blocks.axes is not None:
        y_cols, x_cols, z_cols = blocks.axes
        x1 = xb[:, x_cols].reshape(-1, 3)
        y1 = orthogonal_unit_rows(xb[:, y_cols].reshape(-1, 3), x1, DEFAULT_E2)
        xb[:, y_cols] = y1.reshape(batch, -1, 3)
        if z_cols is not None:
            xb[:, z_cols] = cross_rows(x1, y1).reshape(batch, -1, 3)
    return xb[0] if flat else xb
