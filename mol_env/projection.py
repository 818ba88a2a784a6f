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
    """Row-wise normalisation of (batch, 3) vectors; rows shorter than DEGENERATE become `fallback` ((3,), or
    one row per vector)."""
    norm = np.sqrt(np.einsum("ij,ij->i", v, v))[:, None]
    out = v / np.maximum(norm, DEGENERATE)
    bad = norm[:, 0] < DEGENERATE
    if np.any(bad):
        out[bad] = fallback[bad] if fallback.ndim == 2 else fallback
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
    """The column indices of a layout's projected blocks in three stacked passes (one row of 3 per vector):
    every unit vector normalised (e1 and the segments), every orthogonal vector made orthogonal to its unit
    partner and normalised (e2 to e1, each y1 to its x1), every cross product (e3 = e1 × e2, z1 = x1 × y1)."""

    unit: np.ndarray  # (k, 3): the e1 row, then every <limb>.x1, <limb>.x2
    unit_fallback: np.ndarray  # (k, 3): DEFAULT_E1 for e1, HANGING for a segment
    ortho: np.ndarray  # (m, 3): the e2 row, then every y1
    ortho_to: np.ndarray  # (m, 3): the unit partner of each (e1, the limb's x1)
    cross: np.ndarray  # (c, 3): e3, then every z1
    cross_of: np.ndarray  # (c, 2, 3): the two rows whose cross product each is


def _blocks(variables: BlockLayout) -> _Blocks:
    """`variables`' `_Blocks`, computed once per layout (`BlockLayout.memo`)."""
    return variables.memo("projection", _build_blocks)


def _rows(rows: list[np.ndarray]) -> np.ndarray:
    return np.stack(rows) if rows else np.zeros((0, 3), dtype=int)


def _build_blocks(variables: BlockLayout) -> _Blocks:
    cols = variables.rows
    unit, fallback, ortho, ortho_to, cross, cross_of = [], [], [], [], [], []
    if "e1" in variables:
        unit.append(cols("e1"))
        fallback.append(DEFAULT_E1)
        ortho.append(cols("e2"))
        ortho_to.append(cols("e1"))
        if "e3" in variables:
            cross.append(cols("e3"))
            cross_of.append(np.stack([cols("e1"), cols("e2")]))
    for n in LIMB_NAMES:
        for seg in ("x1", "x2"):
            if f"{n}.{seg}" in variables:
                unit.append(cols(f"{n}.{seg}"))
                fallback.append(HANGING)
    with_y = [n for n in LIMB_NAMES if f"{n}.y1" in variables]
    for n in with_y:
        ortho.append(cols(f"{n}.y1"))
        ortho_to.append(cols(f"{n}.x1"))
    # z1 = x1 × y1 only when every limb with an axis has its z1 (as the NLP builds them)
    if with_y and all(f"{n}.z1" in variables for n in with_y):
        for n in with_y:
            cross.append(cols(f"{n}.z1"))
            cross_of.append(np.stack([cols(f"{n}.x1"), cols(f"{n}.y1")]))
    return _Blocks(
        _rows(unit),
        np.stack(fallback) if fallback else np.zeros((0, 3)),
        _rows(ortho),
        _rows(ortho_to),
        _rows(cross),
        np.stack(cross_of) if cross_of else np.zeros((0, 2, 3), dtype=int),
    )


def project_vector(x: np.ndarray, variables: BlockLayout) -> np.ndarray:
    """The projected copy of `x` ((n,) or (batch, n)) on `variables`' blocks (see the module docstring). Each
    kind of operation runs in one stacked call over every block it applies to (normalisation, orthogonalisation,
    cross product), in that order."""
    x = np.array(x, dtype=float)
    flat = x.ndim == 1
    xb = x[None, :] if flat else x
    if xb.shape[1] != variables.size:
        raise ValueError(f"a vector of this layout has {variables.size} numbers, got {xb.shape[1]}")
    blocks = _blocks(variables)
    batch = xb.shape[0]
    if blocks.unit.size:
        fallback = np.broadcast_to(blocks.unit_fallback, (batch, *blocks.unit_fallback.shape)).reshape(-1, 3)
        xb[:, blocks.unit] = unit_rows(xb[:, blocks.unit].reshape(-1, 3), fallback).reshape(batch, -1, 3)
    if blocks.ortho.size:
        to = xb[:, blocks.ortho_to].reshape(-1, 3)
        ortho = orthogonal_unit_rows(xb[:, blocks.ortho].reshape(-1, 3), to, DEFAULT_E2)
        xb[:, blocks.ortho] = ortho.reshape(batch, -1, 3)
    if blocks.cross.size:
        pairs = xb[:, blocks.cross_of]  # (batch, c, 2, 3)
        xb[:, blocks.cross] = cross_rows(pairs[:, :, 0].reshape(-1, 3), pairs[:, :, 1].reshape(-1, 3)).reshape(
            batch, -1, 3
        )
    return xb[0] if flat else xb
