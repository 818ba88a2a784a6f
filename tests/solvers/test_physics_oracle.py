"""Worked examples with hand-derived answers: the real solver against numbers found with pencil and paper.

Nothing here uses the project's statics code (solvers.nlp.statics_terms, tests/solvers/statics_check.py): each
expected number is derived in the docstring from the robot's published parameters (`coman()`: M = 30 kg,
g = 9.81 m/s², so M g = 294.3 N; forearm m = 0.8 kg with its CoM at 0.45 of its 0.19 m; shank m = 1.9 kg at
0.45 of its 0.201 m) and one rigid-body fact at a time: a weight W at a horizontal lever d loads a joint with
W·d; a body on supports carries its weight on them; a force on a slope needs friction tan(α) of its normal part.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from solvers import PostureProblem, Task, coman, contact, reach

ROBOT = coman()
G = 9.81  # [m/s²]
WEIGHT = 30.0 * G  # M g = 294.3 N
DOWN = np.array([0.0, 0.0, -1.0])


def _solve(task: Task, friction: str = "inscribed"):
    return PostureProblem(ROBOT, task, variant="II", friction=friction).solve(seed=0)


def _one_foot_and_a_reach() -> Task:
    return Task("one_foot", {"rleg": contact((0.0, 0.0, 0.0)), "rarm": reach((0.4, -0.2, 0.8))})


def test_one_point_foot_carries_the_whole_weight_under_the_com() -> None:
    """One point contact, nothing else touches: ΣF = M g ẑ gives F = (0, 0, 294.3) N, and the moment balance about
    the foot (a point contact carries no torque) puts the CoM straight above it: com_x = com_y = 0."""
    sol = _solve(_one_foot_and_a_reach())
    assert sol.success, sol.status
    assert sol.limbs["rleg"].force == pytest.approx([0.0, 0.0, 294.3], abs=1e-6)
    assert sol.com[:2] == pytest.approx([0.0, 0.0], abs=1e-6)


def test_elbow_and_shoulder_of_a_reaching_arm_carry_their_weights_times_the_levers() -> None:
    """A reach carries no force, so the elbow holds only the forearm: τ_elbow = m2 g d2, d2 = 0.45 × the forearm's
    horizontal extent (its CoM sits at 0.45 of it); the forearm of this solve spans 0.1178 m horizontally, so
    d2 = 0.0530 m and |τ_elbow| = 0.8 × 9.81 × 0.0530 = 0.416 N·m. The shoulder holds the upper arm (1.1 kg at 0.45
    of it) and the forearm: τ_shoulder = -Σ r_i × m_i g, r_i from the shoulder to each CoM. Torques are the
    parent's on the child (the solution's convention), horizontal (gravity is vertical): τ = m g (r_y, -r_x, 0)."""
    sol = _solve(_one_foot_and_a_reach())
    assert sol.success, sol.status
    shoulder, elbow, hand = sol.limbs["rarm"].joints
    assert hand == pytest.approx([0.4, -0.2, 0.8], abs=1e-6)
    forearm = hand - elbow
    d2 = 0.45 * float(np.linalg.norm(forearm[:2]))
    assert d2 > 0.03  # a lever worth checking: the forearm is far from vertical here (0.053 m on this optimum)
    elbow_tau = sol.limbs["rarm"].joint_torques[1]
    assert float(np.linalg.norm(elbow_tau)) == pytest.approx(0.8 * G * d2, rel=1e-5)
    r2 = 0.45 * forearm
    assert elbow_tau == pytest.approx(0.8 * G * np.array([r2[1], -r2[0], 0.0]), abs=1e-6)
    r1_upper, r1_fore = 0.45 * (elbow - shoulder), (elbow - shoulder) + r2
    expected = 1.1 * G * np.array([r1_upper[1], -r1_upper[0], 0.0]) + 0.8 * G * np.array([r1_fore[1], -r1_fore[0], 0.0])
    assert sol.limbs["rarm"].joint_torques[0] == pytest.approx(expected, abs=1e-6)


def test_knee_of_a_single_stance_leg_balances_the_weight_and_the_shank() -> None:
    """The stance leg of the same solve: the foot pushes up with M g = 294.3 N at the foot point, the shank's
    1.9 kg hangs at 0.45 of it. About the knee: τ_knee = -(r_foot × F + r_shank × m g), i.e. with F = W ẑ:
    τ_knee = -W (r_y, -r_x, 0)_foot + 1.9 g (r_y, -r_x, 0)_shank, r measured from the knee."""
    sol = _solve(_one_foot_and_a_reach())
    _, knee, foot = sol.limbs["rleg"].joints
    r_foot, r_shank = foot - knee, 0.45 * (foot - knee)
    expected = -WEIGHT * np.array([r_foot[1], -r_foot[0], 0.0]) + 1.9 * G * np.array([r_shank[1], -r_shank[0], 0.0])
    assert np.linalg.norm(r_foot[:2]) > 0.01  # the shank leans: both terms count
    assert sol.limbs["rleg"].joint_torques[1] == pytest.approx(expected, abs=1e-6)


def test_symmetric_two_point_stance_splits_the_weight_in_half() -> None:
    """Two point feet at y = ∓0.08 m on flat ground, arms free: the mirror symmetry of the task (the optimum is
    unique here) and ΣF_z = M g give F_z = 294.3 / 2 = 147.15 N on each foot; ΣF_x = 0 and the mirror give
    F_x = 0; the lateral components may squeeze the feet together but cancel: F_y,r = -F_y,l. The CoM lies on
    the line between the feet, above its midpoint: com_x = com_y = 0."""
    task = Task("two_feet", {"rleg": contact((0.0, -0.08, 0.0)), "lleg": contact((0.0, 0.08, 0.0))})
    sol = _solve(task)
    assert sol.success, sol.status
    fr, fl = sol.limbs["rleg"].force, sol.limbs["lleg"].force
    assert fr[2] == pytest.approx(147.15, abs=1e-5) and fl[2] == pytest.approx(147.15, abs=1e-5)
    assert fr[0] == pytest.approx(0.0, abs=1e-6) and fl[0] == pytest.approx(0.0, abs=1e-6)
    assert fr[1] == pytest.approx(-fl[1], abs=1e-6)
    assert sol.com[:2] == pytest.approx([0.0, 0.0], abs=1e-6)


def _ramp(mu: float, axis: str = "x") -> Task:
    """Both point feet on a 20° slope rising along +x (normal (sin 20°, 0, cos 20°): the sagittal direction Nx
    along the slope) or along +y (normal (0, sin 20°, cos 20°): Ny = Nz × Nx along the slope)."""
    a = math.radians(20.0)
    normal = (math.sin(a), 0.0, math.cos(a)) if axis == "x" else (0.0, math.sin(a), math.cos(a))
    return Task(
        "ramp20",
        {
            "rleg": contact((0.0, -0.08, 0.0), normal=normal, friction=mu),
            "lleg": contact((0.0, 0.08, 0.0), normal=normal, friction=mu),
        },
    )


@pytest.mark.parametrize("axis", ["x", "y"])
@pytest.mark.parametrize(
    ("mu", "friction", "feasible"),
    [
        (0.45, "inscribed", False),  # 0.45 / √2 = 0.318 < tan 20° = 0.364: the pyramid inside the cone is too small
        (0.45, "paper", True),  # eq. 14 as written: 0.45 > 0.364
        (0.55, "inscribed", True),  # 0.55 / √2 = 0.389 > 0.364
    ],
)
def test_friction_limited_stance_on_a_slope(mu: float, friction: str, feasible: bool, axis: str) -> None:
    """The total contact force must be M g ẑ (nothing else pushes). In the slope's frame its normal part is
    W cos 20° = 276.55 N and its part along the slope (Nx for the x slope, Ny for the y slope) is
    -W sin 20° = -100.66 N: a ratio tan 20° = 0.3640 that no distribution over the two feet can lower, since both
    share the frame. The "inscribed" model bounds each tangential axis by μ/√2 · fn, "paper" by μ · fn: the
    stance exists iff tan 20° ≤ k μ, on either axis of the pyramid."""
    sol = _solve(_ramp(mu, axis), friction)
    assert sol.success == feasible, sol.status
    if not feasible:
        assert sol.status == "Infeasible_Problem_Detected"
        return
    a = math.radians(20.0)
    if axis == "x":
        along, nz = np.array([math.cos(a), 0.0, -math.sin(a)]), np.array([math.sin(a), 0.0, math.cos(a)])
    else:
        along, nz = np.array([0.0, math.cos(a), -math.sin(a)]), np.array([0.0, math.sin(a), math.cos(a)])
    total = sol.limbs["rleg"].force + sol.limbs["lleg"].force
    assert total == pytest.approx([0.0, 0.0, 294.3], abs=1e-5)
    assert total @ nz == pytest.approx(276.55, abs=0.01) and total @ along == pytest.approx(-100.66, abs=0.01)
    k = 1.0 / math.sqrt(2.0) if friction == "inscribed" else 1.0
    for n in ("rleg", "lleg"):
        f = sol.limbs[n].force
        assert abs(f @ along) <= k * mu * (f @ nz) + 1e-6


def _single_support(weights=None, robot=ROBOT, torque_limits: bool = False):
    task = Task("one_sole", {"lleg": contact((0.0, 0.073, 0.0), contact_type="patch")})
    return PostureProblem(robot, task, variant="II", weights=weights, torque_limits=torque_limits).solve(seed=0)


@pytest.mark.parametrize(("alpha", "com_xy", "cop"), [((1.0, 0.0, 0.0), (0.0354, 0.073), (0.0, -1.0)),
                                                      ((-1.0, 0.0, 0.0), (-0.0354, 0.073), (0.0, 1.0)),
                                                      ((0.0, 1.0, 0.0), (0.0354, 0.1084), (1.0, -1.0))])  # fmt: skip
def test_pushing_the_base_out_puts_the_com_over_the_edge_of_the_cop_square(alpha, com_xy, cop) -> None:
    """One sole (half-width w = 0.05 m) at (0, 0.073, 0) and an objective that pays for moving the base along α
    (-αᵀb): the base leaves as far as the support allows, so the CoM ends over the edge of the CoP square,
    w / √2 = 0.03536 m from the sole's centre along α (along +y the optimum also takes the front corner). The
    contact torque then holds the whole weight W = 294.3 N at that lever: |T_x|, |T_y| = 294.3 × 0.03536 =
    10.405 N·m, with signs from T = r × F (r the CoP offset, F = W ẑ): T = W (r_y, -r_x, 0)."""
    from solvers import ObjectiveWeights

    sol = _single_support(ObjectiveWeights(alpha=alpha))
    assert sol.success, sol.status
    assert sol.com[:2] == pytest.approx(com_xy, abs=2e-4)
    foot = sol.limbs["lleg"]
    assert foot.force == pytest.approx([0.0, 0.0, 294.3], abs=1e-5)
    assert foot.contact_torque[:2] == pytest.approx([10.405 * cop[0], 10.405 * cop[1]], abs=0.02)  # 0.07 mm of CoP


def test_a_torque_limit_binds_at_its_value() -> None:
    """Standing on one sole needs 16.4 N·m at the hip (9.5 at the knee) on this optimum; with every joint limited
    to |t| ≤ 3 N·m the optimum moves until both stance-leg joints sit at the limit, 3.000 N·m."""
    from dataclasses import replace

    free = _single_support(torque_limits=True)
    assert float(np.linalg.norm(free.limbs["lleg"].joint_torques[0])) > 10.0  # 40 N·m limits do not bind
    weak = replace(ROBOT, limbs={n: replace(limb, torque_limit=3.0) for n, limb in ROBOT.limbs.items()})
    sol = _single_support(robot=weak, torque_limits=True)
    assert sol.success, sol.status
    norms = [float(np.linalg.norm(t)) for ls in sol.limbs.values() for t in ls.joint_torques]
    assert max(norms) <= 3.0 + 1e-5
    assert [float(np.linalg.norm(t)) for t in sol.limbs["lleg"].joint_torques] == pytest.approx([3.0, 3.0], abs=1e-5)


@pytest.mark.parametrize(("torque", "force", "beta"), [(1.0, 0.0, 0.01), (0.5, 2.0, 0.3)])
def test_the_objective_is_eq_8_of_the_solution(torque: float, force: float, beta: float) -> None:
    """Eq. 8 recomputed from the solution's SI figures: Q_τ Σ|t / (M g H)|² + Q_F Σ|F / (M g)|²
    + Q_lin (-αᵀ b / H + β Σ_contacts σ (x1 - x2)ᵀ Nx), M g = 294.3 N, H = 0.95 m, σ = -1 for the legs (knees point
    forward), +1 for the arms; a quadruped, so that legs and arms both count in the β sum."""
    from solvers import ObjectiveWeights, canonical_task

    w = ObjectiveWeights(torque=torque, force=force, beta=beta)
    sol = PostureProblem(ROBOT, canonical_task("quadruped_sym"), variant="II", weights=w).solve(seed=0)
    assert sol.success, sol.status
    mgh = 294.3 * 0.95
    tau = sum(float(np.sum((ls.joint_torques / mgh) ** 2)) for ls in sol.limbs.values())
    forces = sum(float(np.sum((ls.force / 294.3) ** 2)) for ls in sol.limbs.values())
    lin = -sol.base[2] / 0.95
    for name, ls in sol.limbs.items():
        x1, x2 = ls.directions
        sigma = -1.0 if name.endswith("leg") else 1.0
        lin += beta * sigma * float((x1 - x2) @ np.asarray(ls.surface_frame)[0])
    assert sol.objective == pytest.approx(torque * tau + force * forces + lin, abs=1e-9)


def test_the_constraint_blocks_and_bounds_of_a_single_sole() -> None:
    """The constraint blocks in order, each with its size: the unit and handedness rows of the torso, per limb
    its unit rows (2), task (3), friction pyramid (5), CoP square (4), twist (2), in-front row (1, lower bound
    sin 20° = 0.34202: the shank leaves the surface at 20° at least) and joint moments (3 + 3); then ΣF and ΣM
    (3 each). A single *point* contact drops ΣM's vertical row (2 rows); the torque limits add 2 rows per limb,
    bounded by 1 (they are scaled by the limit)."""
    from solvers import build_posture_nlp
    from solvers.ipopt import nlp_layout

    task = Task("one_sole", {"lleg": contact((0.0, 0.073, 0.0), contact_type="patch")})
    nlp = build_posture_nlp(ROBOT, task, joint_limits=False)
    blocks = nlp_layout(nlp)["constraints"]
    free = lambda n: [f"{n}.unit", f"{n}.t2", f"{n}.t1"]  # noqa: E731
    sole = [
        "lleg.unit",
        "lleg.task",
        "lleg.friction",
        "lleg.cop",
        "lleg.torsion",
        "lleg.in_front",
        "lleg.t2",
        "lleg.t1",
    ]
    names = ["torso.unit", "torso.handed", *free("rleg"), *sole, *free("rarm"), *free("larm")]
    assert list(blocks) == [*names, "static.force", "static.moment"]
    sizes = {k: b - a for k, (a, b) in blocks.items()}
    assert [sizes[k] for k in sole] == [2, 3, 5, 4, 2, 1, 3, 3] and sizes["static.moment"] == 3
    a, _ = blocks["lleg.in_front"]
    assert nlp.lbg[a] == pytest.approx(0.3420201, abs=1e-7) and nlp.ubg[a] == math.inf
    a, b = blocks["lleg.cop"]
    assert np.all(nlp.lbg[a:b] == 0.0) and np.all(nlp.ubg[a:b] == math.inf)
    point = build_posture_nlp(ROBOT, _one_foot_and_a_reach(), joint_limits=False)
    a, b = nlp_layout(point)["constraints"]["static.moment"]
    assert b - a == 2
    assert point.parameters.to_dict() == {"rleg.P": [0, 3], "rleg.N": [3, 12], "rleg.mu": [12, 13], "rarm.P": [13, 16]}
    limited = build_posture_nlp(ROBOT, task, joint_limits=False, torque_limits=True)
    a, b = nlp_layout(limited)["constraints"]["lleg.torque_limit"]
    assert b - a == 2 and np.all(limited.ubg[a:b] == 1.0) and np.all(limited.lbg[a:b] == -math.inf)
