"""A limb turned about its root-end line into its joint ranges, at the start of variant III's joint-limited stage.

A two-segment limb whose root and end are fixed has its middle joint anywhere on the swivel circle: turning the
whole limb by an angle φ about the line from its root to its end effector keeps the end effector where it is,
so every target and contact point of the task still holds. It changes the limb's segment directions x1, x2
(and with them the CoM a little, so the wrenches are re-balanced, below) and its joint angles. The optimum of stage II
(no joint limits) may bend a limb the wrong way, e.g. the Talos's right elbow 1.27 rad past its range in
pick_object; stage I then starts far outside its feasible set, and IPOPT needs many iterations or fails.

`turn_into_range` turns only a limb whose middle angle θ lies outside its range (by more than `MIN_MIDDLE_EXCESS`)
while -θ lies inside: θ is the same all around the circle, but taking the middle-joint axis -y1 (turned with the
limb) makes it -θ, and that flip turns the upper segment's frame by π about x1, so the root angles change; the turn
φ ∈ (-π, π] (1° steps) is the one whose root angles (in the limb's own axis order) then leave their ranges least,
the nearest to φ = 0 among equals (`mode="nearest"`, the default), or φ = π (`mode="mirror"`: the middle joint
reflected through the root-end line). Limbs whose middle angle is in range are left alone, however far their root
angles are out (a torso folded past the hips' range is not a limb's swivel to undo: turning such legs too made the
Talos's pick_object worse, `docs/benchmarks.md`). Then, because the segments' masses moved, the wrenches are
re-balanced by `solvers.vector.feasible.project_wrenches` (the least change of the contact forces onto static
equilibrium, then the joint moments exactly). A limb with a proper Euler root (the Talos shoulder) out of its
root ranges is placed by `place_proper_limb`: a free one clamped into them, one with a task turned to less root
excess, the caller's score (the stage's merit, `PostureProblem`) choosing among near-equal turns. Units: the NLP's
normalised ones; angles [rad].
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from solvers.nlp.base import PostureNLP
from solvers.nlp.layout import BlockLayout
from solvers.robots.euler import batch_root_angles, is_proper, root_frame
from solvers.robots.kinematics import middle_angle, root_and_middle_angles
from solvers.robots.model import LIMB_NAMES, Limb, RobotModel
from solvers.vector.feasible import project_wrenches
from solvers.vectors import cross3

TurnMode = Literal["nearest", "mirror"]
TURN_MODES: tuple[TurnMode, ...] = ("nearest", "mirror")
TURN_STEPS = 360  # the turns tried, evenly over (-π, π] (1° apart)
# -179°, ..., 0, ..., 180° for 360 steps [rad]
TURN_ANGLES = (np.arange(TURN_STEPS) - TURN_STEPS // 2 + 1) * (2.0 * np.pi / TURN_STEPS)
# [rad] a middle angle this little past its range is left to the joint-limited stage: coman's arms end stage II
# straight, 0.001-0.06 rad past their 0 bound, in up to half the random starts of a task; turning them (by about
# 95°, the axis flip's price) cost coman's pick_object 28 more iterations in the 28 of 100 starts it touched.
MIN_MIDDLE_EXCESS = 0.1
PROPER_MARGIN = 0.1  # [rad] a free proper-Euler limb placed this far inside its ranges (`place_proper_limb`)
# [rad] a proper-Euler limb with a task: the turns whose root excess is a local minimum over φ within this of the
# least are the candidates (at most `PROPER_CANDIDATES`, 0.2 rad apart), and the caller's score (the stage's merit)
# picks one. The excess has near-equal minima over φ there: the Talos's reaching arm in pick_object (seed 0) leaves
# its ranges by 0.755 rad at φ = 2.548 and by 0.758 at φ = 0.716, and stage I takes 153 against 61 iterations from
# them (docs/robots-proper-euler.md).
PROPER_TIE = 0.1
PROPER_CANDIDATES = 4


@dataclass(frozen=True)
class LimbTurn:
    """What `turn_into_range` did to one limb: the turn φ [rad] about its root-end line, and the root joint's
    summed range excess [rad] (`_root_excess`) before and after; the middle angle went from `middle_before` (out of
    its range) to `middle_after` = -`middle_before` (in it) [rad]."""

    limb: str
    angle: float
    root_excess_before: float
    root_excess_after: float
    middle_before: float
    middle_after: float


def _rotate(v: np.ndarray, u: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Rows: `v` turned by each angle of `phi` [rad] about the unit axis `u` (Rodrigues)."""
    c, s = np.cos(phi)[:, None], np.sin(phi)[:, None]
    return v * c + cross3(u, v) * s + u * float(u @ v) * (1.0 - c)


def _outside(a: np.ndarray | float, lower: float, upper: float) -> np.ndarray:
    """How far [rad] each angle of `a` lies outside [lower, upper] (0 inside)."""
    return np.maximum(np.maximum(lower - np.asarray(a), np.asarray(a) - upper), 0.0)


def _root_excess(E: np.ndarray, X1: np.ndarray, Y1: np.ndarray, limb: Limb) -> np.ndarray:
    """Summed excess [rad] of each row's three root angles (in the limb's root order) over their ranges."""
    angles = batch_root_angles(X1 @ E.T, Y1 @ E.T, limb.root)
    total = np.zeros(len(X1))
    for key, r in limb.ranges.items():
        if key != "middle":
            total += _outside(angles[key], r.lower, r.upper)
    return total


def _root_end_axis(x1: np.ndarray, x2: np.ndarray, limb: Limb, flat_sole: bool) -> np.ndarray | None:
    """The unit line from the limb's root to its end effector (the swivel axis; `flat_sole`: to the ankle of a
    sole in a patch contact, `Limb.end_reach`), or None for a limb folded onto its root (shorter than 1e-9 of its
    reach)."""
    L1, L2 = limb.upper.length, limb.end_reach(flat_sole)
    reach = L1 * x1 + L2 * x2
    dist = float(np.sqrt(reach @ reach))
    return None if dist < 1e-9 * (L1 + L2) else reach / dist


def turn_limb(
    E: np.ndarray,
    x1: np.ndarray,
    x2: np.ndarray,
    y1: np.ndarray,
    limb: Limb,
    mode: TurnMode = "nearest",
    flat_sole: bool = False,
) -> tuple[LimbTurn | None, np.ndarray, np.ndarray, np.ndarray]:
    """(the turn, x1, x2, y1) of one limb: `E` the torso frame (rows e1..e3), x1, x2 the unit segment vectors, y1
    the middle-joint axis (⟂ x1, x2). A turn only when the middle angle lies outside its range (by more than
    `MIN_MIDDLE_EXCESS`) and its negative (the axis -y1) inside: the limb turned about its root-end line by the φ
    whose root angles then leave their ranges least, the nearest to 0 among equals ("nearest"; 1° steps), or by π
    ("mirror": the middle joint reflected through the root-end line). Otherwise (None, x1, x2, y1) unchanged.
    `flat_sole`: the limb is a sole in a patch contact, whose task point is its ankle (`Limb.end_reach`)."""
    theta = middle_angle(x1, x2, y1)
    rng = limb.middle
    if (
        float(_outside(theta, rng.lower, rng.upper)) <= MIN_MIDDLE_EXCESS
        or float(_outside(-theta, rng.lower, rng.upper)) > 0.0
    ):
        return None, x1, x2, y1
    u = _root_end_axis(x1, x2, limb, flat_sole)
    if u is None:
        return None, x1, x2, y1
    phi = np.array([np.pi]) if mode == "mirror" else TURN_ANGLES
    X1, X2, Y1 = _rotate(x1, u, phi), _rotate(x2, u, phi), -_rotate(y1, u, phi)
    excess = _root_excess(E, X1, Y1, limb)
    ok = np.flatnonzero(excess <= float(excess.min()) + 1e-12)
    i = int(ok[np.argmin(np.abs(phi[ok]))])
    before = float(_root_excess(E, x1[None], y1[None], limb)[0])
    turn = LimbTurn(limb.name, float(phi[i]), before, float(excess[i]), theta, middle_angle(X1[i], X2[i], Y1[i]))
    return turn, X1[i], X2[i], Y1[i]


def place_proper_limb(
    E: np.ndarray,
    x1: np.ndarray,
    x2: np.ndarray,
    y1: np.ndarray,
    limb: Limb,
    free: bool,
    flat_sole: bool = False,
    score: Callable[[np.ndarray, np.ndarray, np.ndarray], float] | None = None,
) -> tuple[LimbTurn | None, np.ndarray, np.ndarray, np.ndarray]:
    """A limb with a proper Euler root (`Limb.root_order` a-b-a, the Talos shoulder) whose root angles leave their
    ranges: a `free` limb (no task) is put at its angles clamped into their ranges, `PROPER_MARGIN` inside each
    bound (so off the singular frames β = 0 and π where a range ends there; a free arm of stage II often points
    straight up, β ≈ π); a limb with a task turned about its root-end line (its middle joint kept) by a φ whose
    root angles leave their ranges less: the least excess, or with `score` ((x1, x2, y1) → a merit, lower is
    better) the best scored of the candidate turns (`PROPER_TIE`; one scored NaN or ±inf is taken only if all are, then
    the least excess). Otherwise (None, x1, x2, y1) unchanged."""
    if not is_proper(limb.root_order):
        return None, x1, x2, y1
    conv = limb.root
    angles = root_and_middle_angles(E, x1, y1, x2, conv)
    before = float(_root_excess(E, x1[None], y1[None], limb)[0])
    if before <= 0.0:
        return None, x1, x2, y1
    theta = angles["middle"]
    if free:
        placed = {}
        for key, r in limb.ranges.items():
            m = min(PROPER_MARGIN, 0.25 * (r.upper - r.lower))
            placed[key] = float(np.clip(angles[key], r.lower + m, r.upper - m))
        B = E.T @ root_frame(placed, conv)  # columns z1, y1, -x1 in the world
        z1, Y1, X1 = B[:, 0], B[:, 1], -B[:, 2]
        X2 = np.cos(placed["middle"]) * X1 - np.sin(placed["middle"]) * z1
        after = float(_root_excess(E, X1[None], Y1[None], limb)[0])
        return LimbTurn(limb.name, 0.0, before, after, theta, placed["middle"]), X1, X2, Y1
    u = _root_end_axis(x1, x2, limb, flat_sole)
    if u is None:
        return None, x1, x2, y1
    phi = TURN_ANGLES
    X1s, X2s, Y1s = _rotate(x1, u, phi), _rotate(x2, u, phi), _rotate(y1, u, phi)
    excess = _root_excess(E, X1s, Y1s, limb)
    picks = [i for i in _proper_candidates(phi, excess) if excess[i] < before - 1e-9]
    if not picks:
        return None, x1, x2, y1
    if score is not None and len(picks) > 1:  # a NaN score (`solvers.ipopt.merit` of a non-finite g) never wins
        merits = np.array([score(X1s[i], X2s[i], Y1s[i]) for i in picks], dtype=float)
        i = picks[int(np.argmin(np.where(np.isfinite(merits), merits, np.inf)))]
    else:
        i = picks[0]
    return LimbTurn(limb.name, float(phi[i]), before, float(excess[i]), theta, theta), X1s[i], X2s[i], Y1s[i]


def _proper_candidates(phi: np.ndarray, excess: np.ndarray) -> list[int]:
    """Indices of the turns `phi` [rad] (a circular grid) whose `excess` [rad] is a local minimum within
    `PROPER_TIE` of the least, the least first (the nearest to φ = 0 among equals), at most `PROPER_CANDIDATES`,
    each at least 0.2 rad from those before it."""
    key = excess + 1e-9 * np.abs(phi)
    local = (excess <= np.roll(excess, 1)) & (excess <= np.roll(excess, -1)) & (excess <= excess.min() + PROPER_TIE)
    first = int(np.argmin(key))
    picks: list[int] = []
    for i in (int(j) for j in np.argsort(key, kind="stable")):
        if i == first or local[i]:
            gap = np.abs(np.angle(np.exp(1j * (phi[i] - phi[picks])))) if picks else np.array([np.inf])
            if float(gap.min()) >= 0.2:
                picks.append(i)
        if len(picks) == PROPER_CANDIDATES:
            break
    return picks


def turn_into_range(
    nlp: PostureNLP,
    robot: RobotModel,
    x: np.ndarray,
    p: np.ndarray,
    mode: TurnMode = "nearest",
    score: Callable[[np.ndarray], float] | None = None,
) -> tuple[np.ndarray, list[LimbTurn]]:
    """A copy of `x` (a normalised vector of the joint-limited vector NLP `nlp`, e.g. stage II's optimum read
    into stage I's layout) with every limb whose middle angle is out of its range turned about its root-end line
    (`turn_limb`, module docstring), and the turns made. The wrenches are re-balanced (`p`: the task's
    parameter vector) when a limb turned. `score` (a vector of `nlp` → its merit, lower is better) chooses among
    the candidate turns of a proper-Euler limb with a task (`place_proper_limb`)."""
    V = nlp.variables
    x = np.array(x, dtype=float).reshape(-1)
    E = np.stack([V.get(x, f"e{i}") for i in (1, 2, 3)])
    turns = []
    for n in LIMB_NAMES:
        if f"{n}.y1" not in V:
            continue
        x1, x2, y1 = V.get(x, f"{n}.x1"), V.get(x, f"{n}.x2"), V.get(x, f"{n}.y1")
        turn, x1, x2, y1 = turn_limb(E, x1, x2, y1, robot.limbs[n], mode, flat_sole=f"{n}.T" in V)
        if turn is None:  # a proper Euler root out of its ranges (`place_proper_limb`)
            free = f"{n}.task" not in nlp.constraints.blocks
            limb_score = None if score is None else _limb_score(V, x, n, score)
            turn, x1, x2, y1 = place_proper_limb(
                E, x1, x2, y1, robot.limbs[n], free, flat_sole=f"{n}.T" in V, score=limb_score
            )
        if turn is not None:
            _put_limb(V, x, n, x1, x2, y1)
            turns.append(turn)
    if turns:
        x = project_wrenches(nlp, x, p)
    return x, turns


def _put_limb(V: BlockLayout, x: np.ndarray, limb: str, x1: np.ndarray, x2: np.ndarray, y1: np.ndarray) -> None:
    """`limb`'s unit segment vectors x1, x2 and middle-joint axis y1 written into the vector `x` (layout `V`), in
    place, with its root frame's z1 = x1 × y1 where the layout has one."""
    V.put(x, f"{limb}.x1", x1)
    V.put(x, f"{limb}.x2", x2)
    V.put(x, f"{limb}.y1", y1)
    if f"{limb}.z1" in V:
        V.put(x, f"{limb}.z1", cross3(x1, y1))


def _limb_score(
    V: BlockLayout, x: np.ndarray, limb: str, score: Callable[[np.ndarray], float]
) -> Callable[[np.ndarray, np.ndarray, np.ndarray], float]:
    """(x1, x2, y1) of `limb` → `score` of a copy of `x` with them in place of the limb's, written as
    `turn_into_range` writes a turn (`_put_limb`)."""

    def limb_score(x1: np.ndarray, x2: np.ndarray, y1: np.ndarray) -> float:
        y = x.copy()
        _put_limb(V, y, limb, x1, x2, y1)
        return float(score(y))

    return limb_score
