"""A predicted start made feasible for the equality constraints of the vector NLP, before IPOPT sees it.

A learned guess (`training.guessers`) has unit vectors but misses the kinematic equalities by about 1e-2
(normalised): its end effectors do not reach their targets, its knee axes are not orthogonal to both segments, and
its wrenches do not balance. `feasible_guess` projects it, keeping the torso orientation:

1. the torso frame: Gram-Schmidt on e1, e2, then e3 = e1 × e2; the base b moved by the least amount (a few
   rounds) that brings every target within reach, if one is out of reach;
2. each placed limb (reach or contact): the end effector put on its target. For a two-segment limb of lengths
   L1, L2 the middle joint lies on the swivel circle {k : |k - root| = L1, |target - k| = L2}; the new middle
   joint is the point of that circle closest to the guess's, so x1 = (k - root)/L1, x2 = (target - k)/L2 are
   the closest segment directions that reach the target (closed form). A target beyond reach gets the straight
   limb towards it (the constraint stays violated by the missing length); free limbs are only normalised;
3. the knee/elbow axis (joint-limited stage), which must be orthogonal to x1 and x2: for a placed limb the guess's
   y1 made orthogonal to the root-target line, and the middle joint taken on the swivel circle in the plane
   orthogonal to it, on the side whose middle angle lies in the joint's range; for a free limb y1 made
   orthogonal to x1 and x2 made orthogonal to y1; then z1 = x1 × y1;
4. the wrenches (`forces=True`): the contact forces and torques moved by the least change (least squares, the
   minimum-norm correction) onto static equilibrium (eq. 12) for the projected posture's CoM, then the joint
   moments t1, t2 set to the moment balance of eq. 6, which they enter linearly with unit coefficient.

The multipliers of the guess are not touched. Units: the NLP's normalised ones (lengths by H, forces by M g).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import casadi as ca
import numpy as np

from solvers.nlp.base import PostureNLP, parameter_vector
from solvers.robots.kinematics import middle_angle
from solvers.robots.model import LIMB_NAMES, Limb, RobotModel
from solvers.tasks.task import LimbTask, Task
from solvers.vectors import cross3

_TINY = 1e-12
REACH_MARGIN = 1e-3  # a target is brought within (1 - this) of the limb's full reach by moving the base
REACH_ROUNDS = 5


@dataclass(frozen=True)
class _Balance:
    """The CasADi functions of one NLP's wrench equalities: rows and columns are indices into g and w."""

    fg: ca.Function  # (w, p) -> (g, d g[balance rows] / d w[wrench columns])
    balance_rows: np.ndarray  # static.force, static.moment
    wrench_cols: np.ndarray  # every <limb>.F, <limb>.T
    moment_rows: list[tuple[slice, slice]]  # (constraint rows, variable columns) of each <limb>.t1, .t2


_CACHE: dict[int, tuple[weakref.ref[PostureNLP], _Balance]] = {}


def _indices(blocks: dict[str, slice], names: list[str]) -> np.ndarray:
    parts = [np.arange(blocks[n].start, blocks[n].stop) for n in names]
    return np.concatenate(parts) if parts else np.zeros(0, dtype=int)


def _balance(nlp: PostureNLP) -> _Balance:
    """The wrench functions of `nlp`, built on first use (about 10 ms), then kept while `nlp` lives."""
    key = id(nlp)
    hit = _CACHE.get(key)
    if hit is not None and hit[0]() is nlp:
        return hit[1]
    G, V = nlp.constraints.blocks, nlp.variables.blocks
    rows = _indices(G, [n for n in ("static.force", "static.moment") if n in G])
    cols = _indices(V, [n for n in V if n.endswith((".F", ".T"))])
    jac = ca.jacobian(nlp.g[rows.tolist()], nlp.w[cols.tolist()]) if rows.size and cols.size else ca.SX(0, 0)
    fg = ca.Function("feasible_balance", [nlp.w, nlp.p], [nlp.g, ca.densify(jac)])
    moments = [(G[f"{n}.{t}"], V[f"{n}.{t}"]) for n in LIMB_NAMES for t in ("t1", "t2") if f"{n}.{t}" in G]
    out = _Balance(fg, rows, cols, moments)
    _CACHE[key] = (weakref.ref(nlp, lambda _, k=key: _CACHE.pop(k, None)), out)
    return out


def _unit(v: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    n = float(np.sqrt(v @ v))
    return v / n if n > _TINY else fallback


def _across(v: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The part of `v` orthogonal to the unit `u`, normalised; an axis orthogonal to `u` where it vanishes."""
    w = v - u * float(v @ u)
    if float(w @ w) < 1e-18:
        w = cross3(u, np.array([0.0, 0.0, 1.0]) if abs(u[2]) < 0.9 else np.array([1.0, 0.0, 0.0]))
    return _unit(w, w)


def chain_end(limb: Limb, lt: LimbTask) -> tuple[np.ndarray, float]:
    """(The point [m] the limb's two segments must reach for its task, the lower length [m] that reaches it): the
    target and `Limb.end_reach`, or for a flat sole with an ankle height the ankle above the target."""
    flat = lt.mode == "contact" and lt.contact_type == "patch"
    if flat and limb.sole_height > 0:
        return lt.point + limb.sole_height * lt.frame[2], limb.lower.length
    return lt.point, limb.end_reach(flat)


def _swivel(
    root: np.ndarray,
    target: np.ndarray,
    limb: Limb,
    H: float,
    x1: np.ndarray,
    x2: np.ndarray,
    y1: np.ndarray | None,
    lower: float | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(x1, x2, y1) of the limb from `root` to `target` (normalised) whose middle joint lies on the swivel circle
    (see the module docstring). Without a knee axis `y1`, the circle point closest to the guess's middle joint;
    with one, the circle point in the plane orthogonal to `y1` made orthogonal to the root-target line (the
    axis then changes least: it must be orthogonal to that line), on the side whose middle angle lies in the
    joint's range (else the side nearer the guess's middle joint), and y1 is that axis. `lower`: the lower
    segment's length to `target` [m] (default `Limb.lower.length`)."""
    L1, L2 = limb.upper.length / H, (limb.lower.length if lower is None else lower) / H
    d = target - root
    dist = float(np.sqrt(d @ d))
    if dist < _TINY:
        return x1, x2, y1
    u = d / dist
    if dist >= L1 + L2:  # out of reach: the straight limb towards the target
        return u.copy(), u.copy(), None if y1 is None else _across(y1, u)
    dist = max(dist, abs(L1 - L2) + _TINY)
    a = (dist * dist + L1 * L1 - L2 * L2) / (2.0 * dist)  # root → circle centre, along u
    rho = float(np.sqrt(max(L1 * L1 - a * a, 0.0)))
    side = x1 - u * float(x1 @ u)  # the guess's middle joint, across the root-target line
    if float(side @ side) < 1e-18:
        side = -x2 + u * float(x2 @ u)

    def place(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        knee = root + a * u + rho * w
        return (knee - root) / L1, (target - knee) / L2

    if y1 is None:
        return (*place(_across(side, u)), None)
    axis = _across(y1, u)
    w = cross3(axis, u)
    options = []
    for sign in (1.0, -1.0):
        n1, n2 = place(sign * w)
        theta = middle_angle(n1, n2, axis)
        outside = max(limb.middle.lower - theta, theta - limb.middle.upper, 0.0)
        options.append((outside, -sign * float(w @ side), n1, n2))
    best = min(options, key=lambda o: (o[0], o[1]))
    return best[2], best[3], axis


def _free_limb(x1: np.ndarray, x2: np.ndarray, y1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(x2, y1) of a limb without a target: the guess's axis made ⟂ x1, then x2 made ⟂ that axis (the least
    change of both; rebuilding the axis from x1 × x2 would turn it by up to 90° on a nearly straight limb)."""
    axis = _across(y1, x1)
    return _across(x2, axis), axis


def is_vector_layout(nlp: PostureNLP) -> bool:
    """Whether `nlp` is a vector-model NLP (base, torso frame and segment vectors are variables)."""
    V = nlp.variables
    return all(n in V for n in ("b", "e1", "e2", "e3")) and all(f"{n}.x1" in V for n in LIMB_NAMES)


def _root(limb: Limb, H: float, b: np.ndarray, frame: tuple[np.ndarray, np.ndarray, np.ndarray]) -> np.ndarray:
    s = np.asarray(limb.root_offset, dtype=float) / H
    return b + s[0] * frame[0] + s[1] * frame[1] + s[2] * frame[2]


def _within_reach(
    robot: RobotModel, task: Task, b: np.ndarray, frame: tuple[np.ndarray, np.ndarray, np.ndarray]
) -> np.ndarray:
    """The base `b` moved (a few rounds, each by the mean of the missing lengths towards the targets) until every
    placed limb's target lies within `REACH_MARGIN` of its full reach, where that is possible."""
    H = robot.height
    for _ in range(REACH_ROUNDS):
        shift, short = np.zeros(3), 0
        for n in LIMB_NAMES:
            limb, lt = robot.limbs[n], task.limbs[n]
            if lt.mode == "free":
                continue
            point, lower = chain_end(limb, lt)
            d = point / H - _root(limb, H, b, frame)
            dist = float(np.sqrt(d @ d))
            reach = (1.0 - REACH_MARGIN) * (limb.upper.length + lower) / H
            if dist > reach:
                shift += (dist - reach) * d / dist
                short += 1
        if not short:
            break
        b = b + shift / short
    return b


def project_posture(nlp: PostureNLP, robot: RobotModel, task: Task, x: np.ndarray) -> np.ndarray:
    """Steps 1-3 of the module docstring on a copy of `x` (a vector-model NLP's normalised vector)."""
    V, H = nlp.variables, robot.height
    x = np.array(x, dtype=float).reshape(-1)
    e1 = _unit(V.get(x, "e1"), np.array([1.0, 0.0, 0.0]))
    e2 = V.get(x, "e2")
    e2 = _unit(e2 - e1 * float(e2 @ e1), np.array([0.0, 1.0, 0.0]))
    e3 = cross3(e1, e2)
    for name, e in (("e1", e1), ("e2", e2), ("e3", e3)):
        V.put(x, name, e)
    b = _within_reach(robot, task, V.get(x, "b"), (e1, e2, e3))
    V.put(x, "b", b)
    for n in LIMB_NAMES:
        limb, lt = robot.limbs[n], task.limbs[n]
        x1 = _unit(V.get(x, f"{n}.x1"), np.array([0.0, 0.0, -1.0]))
        x2 = _unit(V.get(x, f"{n}.x2"), np.array([0.0, 0.0, -1.0]))
        y1 = V.get(x, f"{n}.y1") if f"{n}.y1" in V else None
        if lt.mode != "free":
            root = _root(limb, H, b, (e1, e2, e3))
            point, lower = chain_end(limb, lt)
            x1, x2, y1 = _swivel(root, point / H, limb, H, x1, x2, y1, lower)
        elif y1 is not None:
            x2, y1 = _free_limb(x1, x2, y1)
        V.put(x, f"{n}.x1", x1)
        V.put(x, f"{n}.x2", x2)
        if y1 is not None:
            V.put(x, f"{n}.y1", y1)
            if f"{n}.z1" in V:
                V.put(x, f"{n}.z1", cross3(x1, y1))
    return x


def project_wrenches(nlp: PostureNLP, x: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Step 4 of the module docstring on a copy of `x`: forces and torques onto static equilibrium by the
    least change, then the joint moments from moment balance (`p`: the task's parameter vector)."""
    x = np.array(x, dtype=float).reshape(-1)
    bal = _balance(nlp)
    if bal.balance_rows.size and bal.wrench_cols.size:
        g, jac = bal.fg(x, p)
        r = np.asarray(g).reshape(-1)[bal.balance_rows]
        step, *_ = np.linalg.lstsq(np.asarray(jac), -r, rcond=None)
        x[bal.wrench_cols] += step
    if bal.moment_rows:  # t1, t2 enter their rows with unit coefficient and no other row: one exact step
        g = np.asarray(bal.fg(x, p)[0]).reshape(-1)
        for rows, cols in bal.moment_rows:
            x[cols] -= g[rows]
    return x


def feasible_guess(nlp: PostureNLP, robot: RobotModel, task: Task, x: np.ndarray, *, forces: bool = True) -> np.ndarray:
    """`x` (a normalised start of `nlp`, e.g. a learned guess) projected onto the NLP's equality constraints.

    For a vector-model NLP (`is_vector_layout`), the module docstring's steps: the torso frame orthonormal, each
    placed limb's end effector on its target (a point of the swivel circle), the knee/elbow axes orthogonal
    to both segments, and with `forces` the contact wrenches in static equilibrium and the joint
    moments in moment balance. Afterwards every equality of the NLP holds to rounding (about 1e-15) except a
    target out of reach of the guess's base and, with a single point contact, the horizontal moment rows (the
    CoM must lie above the contact, which moving forces cannot achieve). Inequalities (friction, joint limits)
    are not enforced. The torso orientation is kept, the base b too unless a target is out of its reach; the
    guess's multipliers are not touched (pass them on with the projected vector).

    Any other NLP (the joint-space formulation) gets `x` back unchanged (a copy). `task` has the structure `nlp`
    was built for; about 1 ms per call on the loaded 2-core benchmark machine (docs/speed.md).
    """
    x = np.array(x, dtype=float).reshape(-1)
    if x.size != nlp.n_variables:
        raise ValueError(f"a vector of this NLP has {nlp.n_variables} numbers, got {x.size}")
    if not is_vector_layout(nlp):
        return x
    x = project_posture(nlp, robot, task, x)
    if forces:
        x = project_wrenches(nlp, x, parameter_vector(nlp, task))
    return x
