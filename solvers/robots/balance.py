"""Contact wrenches that hold the real robot, nearest to the solved ones (`real_statics(..., balance=True)`).

The solved wrenches balance the lumped model, not the real robot, whose CoM lies a few millimetres to
centimetres elsewhere. Here they change as little as possible (Σ |Δf|² + |Δτ|² / `BALANCE_LEVER`², forces [N],
torques about the contact points [N·m]) so that the real robot's floating base is in equilibrium, and so that
every contact stays one the real robot can have:

* the normal force is not negative, the tangential force inside the pyramid inscribed in Coulomb's cone
  (|f·t| ≤ μ/√2 · f_n along the contact's two tangents, the NLP's own friction model);
* a sole's CoP lies inside its real support polygon (`Support`: the convex hull of the foot's collision
  primitives at the sole, else the model's square), in the sole's own frame at the real posture.

Solved with SLSQP from the nearest wrenches that balance the base alone; when no wrench satisfies all of it,
those are kept and `feasible` is False (the posture cannot hold on the real robot: the report says by how much
each CoP leaves its sole).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

BALANCE_LEVER = 0.1  # [m] a contact torque change of 1 N·m weighs like a force change of 10 N
CONSTRAINT_TOL = 1e-6  # [N] slack allowed on each inequality of a feasible balance


@dataclass(frozen=True)
class Support:
    """A contact's surface: `frame` (columns: the sole's or the surface's x, y and normal, world), friction μ,
    and for a sole its support polygon (counter-clockwise (x, y) vertices around the contact point, [m])."""

    frame: np.ndarray
    friction: float
    polygon: tuple[tuple[float, float], ...] | None = None


def cop_in_sole(wrench: np.ndarray, support: Support) -> np.ndarray:
    """The CoP (x, y) [m] of `wrench` (force, torque about the contact point) in the sole's frame."""
    f, m = wrench[:3], wrench[3:]
    n = support.frame[:, 2]
    r = np.cross(n, m) / max(float(f @ n), 1e-9)
    return support.frame[:, :2].T @ r


def polygon_margin(point: np.ndarray, polygon: tuple[tuple[float, float], ...]) -> float:
    """Signed distance [m] of `point` inside the convex `polygon` (negative: outside)."""
    a, b = _halfspaces(polygon)
    return float(np.min((b - a @ point) / np.linalg.norm(a, axis=1)))


def _halfspaces(polygon: tuple[tuple[float, float], ...]) -> tuple[np.ndarray, np.ndarray]:
    """(A, b) with A p ≤ b inside the counter-clockwise `polygon`."""
    v = np.asarray(polygon, dtype=float)
    edges = np.roll(v, -1, axis=0) - v
    a = np.column_stack([edges[:, 1], -edges[:, 0]])  # outward normals of a counter-clockwise polygon
    return a, np.einsum("ij,ij->i", a, v)


def _rows(support: Support, patch: bool) -> np.ndarray:
    """Rows G of the inequalities G x ≥ 0 of one contact's wrench x ((f) or (f, τ))."""
    t1, t2, n = support.frame[:, 0], support.frame[:, 1], support.frame[:, 2]
    size = 6 if patch else 3
    k = support.friction / math.sqrt(2.0)
    rows = []

    def row(force: np.ndarray, torque: np.ndarray | None = None) -> None:
        r = np.zeros(size)
        r[:3] = force
        if torque is not None:
            r[3:] = torque
        rows.append(r)

    row(n)
    for t in (t1, t2):
        row(k * n - t)
        row(k * n + t)
    if patch and support.polygon is not None:
        a, b = _halfspaces(support.polygon)
        # CoP r = (n × τ) / f_n; a·(t1·r, t2·r) ≤ b  ⇔  b f_n − (a_x t1 + a_y t2)·(n × τ) ≥ 0
        for (ax, ay), bi in zip(a, b, strict=True):
            w = ax * t1 + ay * t2
            row(bi * n, -np.cross(w, n))  # w·(n × τ) = τ·(w × n)
    return np.asarray(rows)


def balance_wrenches(
    maps: dict[str, np.ndarray],
    x0: dict[str, np.ndarray],
    patch: dict[str, bool],
    supports: dict[str, Support],
    gravity: np.ndarray,
) -> tuple[dict[str, np.ndarray], bool]:
    """(wrenches nearest to `x0` that balance `gravity` on the floating base, feasible). `maps[n]` takes the
    contact's wrench (force, torque about its point) to generalized forces; point contacts keep no torque."""
    names = list(maps)
    A = np.hstack([maps[n][:6] if patch[n] else maps[n][:6, :3] for n in names])
    scale = np.concatenate([np.r_[np.ones(3), np.full(3, BALANCE_LEVER)] if patch[n] else np.ones(3) for n in names])
    start = np.concatenate([x0[n] if patch[n] else x0[n][:3] for n in names])
    As = A * scale  # in scaled variables y = x / scale the objective is |y - y0|²
    y0 = start / scale
    y_eq = y0 + As.T @ np.linalg.lstsq(As @ As.T, gravity[:6] - A @ start, rcond=None)[0]
    blocks, k = [], 0
    G = np.zeros((0, len(start)))
    for n in names:
        size = 6 if patch[n] else 3
        rows = _rows(supports[n], patch[n]) * scale[k : k + size]
        block = np.zeros((len(rows), len(start)))
        block[:, k : k + size] = rows
        blocks.append(block)
        k += size
    G = np.vstack(blocks) if blocks else G
    result = minimize(
        lambda y: float((y - y0) @ (y - y0)),
        y_eq,
        jac=lambda y: 2.0 * (y - y0),
        constraints=[
            {"type": "eq", "fun": lambda y: As @ y - gravity[:6], "jac": lambda y: As},
            {"type": "ineq", "fun": lambda y: G @ y, "jac": lambda y: G},
        ],
        method="SLSQP",
        options={"maxiter": 200, "ftol": 1e-12},
    )
    y = result.x
    feasible = bool(
        result.success
        and np.all(G @ y >= -CONSTRAINT_TOL)
        and np.allclose(As @ y, gravity[:6], atol=1e-6 * max(1.0, float(np.abs(gravity[:6]).max())))
    )
    if not feasible:
        y = y_eq
    x = y * scale
    out, k = {}, 0
    for n in names:
        size = 6 if patch[n] else 3
        out[n] = x[k : k + size] if patch[n] else np.concatenate([x[k : k + size], x0[n][3:]])
        k += size
    return out, feasible
