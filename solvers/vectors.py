"""3-vector helpers for the numeric side (starts, statics, kinematics): the same IEEE operations as numpy's, at a
fraction of the call cost (`np.cross` on two 3-vectors costs ~24 µs, `cross3` ~1.6 µs, bit-identical)."""

from __future__ import annotations

import numpy as np


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b of two 3-vectors, computed as `np.cross` does."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise a × b of (batch, 3) arrays, each row computed as `cross3` does (np.cross costs ~70 µs a call)."""
    x = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    y = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    z = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return np.stack([x, y, z], axis=1)


def unit(v: np.ndarray) -> np.ndarray:
    """`v` / |v| (for a nonzero `v`)."""
    return v / np.linalg.norm(v)
