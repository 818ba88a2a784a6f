"""CasADi terms shared by every posture formulation: constraint collection, the per-limb contact and
joint-moment constraints, static equilibrium and the objective (paper eqs. 8/9, 10/11, 12-15).

A formulation supplies, per limb, symbolic (normalised) root position and segment vectors x1, x2 — free
variables in the vector model, functions of q in the joint-space model — and these functions add the same
constraints in the same order to both. Normalisation: lengths by H, masses by M, forces by M g, torques by
M g H.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as ca

from solvers.nlp.contact_model import cop_half_width, torsion_coefficient
from solvers.nlp.layout import BlockLayout
from solvers.nlp.objective import ObjectiveWeights
from solvers.robots.model import LIMB_NAMES, UP, Limb, RobotModel
from solvers.tasks.task import Task


class Constraints:
    """Collects constraint blocks with bounds."""

    def __init__(self) -> None:
        self.exprs: list[ca.SX] = []
        self.lb: list[float] = []
        self.ub: list[float] = []
        self.layout = BlockLayout()

    def eq(self, name: str, e: ca.SX) -> None:
        self._add(name, e, 0.0, 0.0)

    def geq(self, name: str, e: ca.SX, lo: float = 0.0) -> None:
        self._add(name, e, lo, math.inf)

    def between(self, name: str, e: ca.SX, lo: float, hi: float) -> None:
        self._add(name, e, lo, hi)

    def _add(self, name: str, e: ca.SX, lo: float, hi: float) -> None:
        e = ca.vec(e)
        n = int(e.numel())
        self.layout.add(name, n)
        self.exprs.append(e)
        self.lb += [lo] * n
        self.ub += [hi] * n


@dataclass
class Sums:
    """Running sums over the limbs: net contact force and moment, and the objective's three sums."""

    force: ca.SX = field(default_factory=lambda: ca.SX.zeros(3))
    moment: ca.SX = field(default_factory=lambda: ca.SX.zeros(3))
    tau: ca.SX = field(default_factory=lambda: ca.SX(0))
    force_sq: ca.SX = field(default_factory=lambda: ca.SX(0))
    beta: ca.SX = field(default_factory=lambda: ca.SX(0))


def add_wrench_variables(V: BlockLayout, task: Task, limb: str, has_torques: bool) -> None:
    """Append one limb's wrench blocks, shared by every formulation: its contact force `<limb>.F` (3, contacts),
    contact torque `<limb>.T` (3, patches) and Cartesian joint moments `<limb>.t1`, `<limb>.t2` (3 each, when
    torques are variables)."""
    lt = task.limbs[limb]
    if lt.mode == "contact":
        V.add(f"{limb}.F", 3)
        if lt.contact_type == "patch":
            V.add(f"{limb}.T", 3)
    if has_torques:
        V.add(f"{limb}.t1", 3)
        V.add(f"{limb}.t2", 3)


def task_parameters(task: Task) -> BlockLayout:
    """The parameter blocks of a task structure, shared by every formulation: per placed limb its target
    `<limb>.P` (3), per contact its surface frame `<limb>.N` (9, rows Nx, Ny, Nz) and μ `<limb>.mu` (1)."""
    P = BlockLayout()
    for n in LIMB_NAMES:
        lt = task.limbs[n]
        if lt.mode != "free":
            P.add(f"{n}.P", 3)
        if lt.mode == "contact":
            P.add(f"{n}.N", 9)
            P.add(f"{n}.mu", 1)
    return P


def limb_mass_moment(robot: RobotModel, limb: Limb, root: ca.SX, x1: ca.SX, x2: ca.SX) -> ca.SX:
    """m̂1 · c1 + m̂2 · c2, the limb's share of the CoM (normalised: lengths by H, masses by M), from its root
    joint and segment directions x1, x2; the same in both formulations."""
    H, M = robot.height, robot.total_mass
    L1, L2 = limb.upper.length / H, limb.lower.length / H
    m1, m2 = limb.upper.mass / M, limb.lower.mass / M
    u1, u2 = limb.upper.com_ratio, limb.lower.com_ratio
    return m1 * (root + u1 * L1 * x1) + m2 * (root + L1 * x1 + u2 * L2 * x2)


def add_limb_terms(
    G: Constraints,
    v: Callable[[str], ca.SX],
    par: Callable[[str], ca.SX],
    robot: RobotModel,
    limb: Limb,
    task: Task,
    root: ca.SX,
    x1: ca.SX,
    x2: ca.SX,
    *,
    mu_scale: float,
    has_torques: bool,
    torque_limits: bool,
    sums: Sums,
    cop_square: bool = True,
) -> None:
    """One limb's task (eq. 10/11), contact (eq. 14, CoP square, twist bound, eq. 15) and joint-moment
    (eq. 6/13) constraints; `v` and `par` give the variable and parameter blocks by name.

    A foot with an ankle height h (`Limb.sole_height` > 0) in a patch contact: the lower segment ends at the
    ankle, which the task puts at the contact point plus h along the surface normal (still linear in the vector
    model: the surface frame is a parameter), and the contact wrench acts at the sole, h below the ankle, in the
    joint moments. Otherwise its task point is the sole folded along the segment (`Limb.end_reach`)."""
    H, M = robot.height, robot.total_mass
    n = limb.name
    mode, ctype = task.limbs[n].mode, task.limbs[n].contact_type
    flat_sole = mode == "contact" and ctype == "patch"
    L1, L2 = limb.upper.length / H, limb.lower.length / H
    Le = limb.end_reach(flat_sole) / H  # middle joint to the task's point along x2: L2 unless folded
    m1, m2 = limb.upper.mass / M, limb.lower.mass / M
    u1, u2 = limb.upper.com_ratio, limb.lower.com_ratio
    grav = -ca.DM(UP)  # normalised gravity acceleration direction; force of gravity on mass fraction m̂ is m̂·grav
    F = ca.SX.zeros(3)
    T = ca.SX.zeros(3)
    sole = None  # the sole below the ankle along the surface normal (normalised), for a flat sole with h > 0
    if mode != "free":
        target = par(f"{n}.P") / H
        if flat_sole and limb.sole_height > 0:
            sole = (limb.sole_height / H) * ca.reshape(par(f"{n}.N"), 3, 3).T[2, :].T
            G.eq(f"{n}.task", root + L1 * x1 + L2 * x2 - (target + sole))  # eq. 10, the ankle above the target
        else:
            G.eq(f"{n}.task", root + L1 * x1 + Le * x2 - target)  # eq. 10 (linear in the vector model)

    def end() -> ca.SX:  # middle joint to the end point, where the contact force acts (a fresh expression each
        return Le * x2 if sole is None else L2 * x2 - sole  # time, as the terms were written before the ankle)

    if mode == "contact":
        N = ca.reshape(par(f"{n}.N"), 3, 3).T  # rows Nx, Ny, Nz
        nx, ny, nz = N[0, :].T, N[1, :].T, N[2, :].T
        F = v(f"{n}.F")
        fn = ca.dot(F, nz)
        mu = par(f"{n}.mu") * mu_scale
        G.geq(
            f"{n}.friction",
            ca.vertcat(
                fn,
                mu * fn - ca.dot(F, nx),
                mu * fn + ca.dot(F, nx),
                mu * fn - ca.dot(F, ny),
                mu * fn + ca.dot(F, ny),
            ),
        )  # eq. 14
        if ctype == "patch":
            Tl = v(f"{n}.T")
            T = Tl[0] * nx + Tl[1] * ny + Tl[2] * nz
            half = cop_half_width(limb) / H  # CoP square inscribed in the sole at any yaw
            twist = torsion_coefficient(limb, 1.0) / H * mu  # |T·Nz| <= this · fn
            if cop_square:  # else the foot's polygon, `solvers.nlp.sole_polygon` (joint-limited stage)
                G.geq(
                    f"{n}.cop", ca.vertcat(half * fn - Tl[0], half * fn + Tl[0], half * fn - Tl[1], half * fn + Tl[1])
                )
            G.geq(f"{n}.torsion", ca.vertcat(twist * fn - Tl[2], twist * fn + Tl[2]))
        # eq. 15 with a margin: the lower segment leaves the surface at >= min_surface_angle
        G.geq(f"{n}.in_front", -ca.dot(x2, nz), math.sin(limb.min_surface_angle))
        sums.force += F
        sums.moment += ca.cross(target, F) + T
        sigma = 1.0 if limb.middle_joint_points == "backward" else -1.0
        sums.beta += sigma * ca.dot(x1 - x2, nx)
    sums.force_sq += ca.sumsqr(F)

    if has_torques:
        t1, t2 = v(f"{n}.t1"), v(f"{n}.t2")
        g1, g2 = m1 * grav, m2 * grav
        # moment balance of everything distal to each joint (static eq. 6), torques parent → child
        G.eq(f"{n}.t2", t2 + ca.cross(u2 * L2 * x2, g2) + ca.cross(end(), F) + T)
        G.eq(
            f"{n}.t1",
            t1 + ca.cross(u1 * L1 * x1, g1) + ca.cross(L1 * x1 + u2 * L2 * x2, g2) + ca.cross(L1 * x1 + end(), F) + T,
        )
        sums.tau += ca.sumsqr(t1) + ca.sumsqr(t2)
        if torque_limits:
            lim2 = (limb.torque_limit / (robot.weight * H)) ** 2  # scaled to 1 so the tolerance is relative
            G.between(f"{n}.torque_limit", ca.vertcat(ca.sumsqr(t1), ca.sumsqr(t2)) / lim2, -math.inf, 1.0)


def add_equilibrium(G: Constraints, task: Task, com: ca.SX, sums: Sums) -> None:
    """Static equilibrium of the whole robot (eq. 12), `com` normalised (masses sum to 1)."""
    up = ca.DM(UP)
    G.eq("static.force", sums.force - up)  # eq. 12: Σ F = M g (upward), normalised
    moment = sums.moment - ca.cross(com, up)
    contacts = task.contacts()
    if len(contacts) == 1 and task.limbs[contacts[0]].contact_type == "point":
        # One point contact: the force rows fix F = M g ẑ, so the vertical moment row reads 0 = 0; a redundant
        # equality makes the Jacobian rank-deficient and IPOPT's restoration fail. (A patch has a torsional
        # moment variable, so its row is a genuine constraint, also on a tilted surface.)
        moment = moment[:2]
    G.eq("static.moment", moment)


def objective(weights: ObjectiveWeights, b: ca.SX, sums: Sums) -> ca.SX:
    """Eq. 8 (eq. 9 with b = b(q)): Q_tau Σ|t|² + Q_F Σ|F|² + Q_lin (-αᵀb + β Σ σ (x1 - x2)ᵀ Nx)."""
    return (
        weights.torque * sums.tau
        + weights.force * sums.force_sq
        + weights.linear * (-ca.dot(ca.DM(weights.alpha), b) + weights.beta * sums.beta)
    )
