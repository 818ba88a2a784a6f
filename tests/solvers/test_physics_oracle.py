"""Worked examples with hand-derived answers: the real solver against numbers found with pencil and paper.

Nothing here uses the project's statics code (solvers.statics_terms, tests/solvers/statics_check.py): each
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


def _ramp(mu: float) -> Task:
    """Both point feet on a 20° slope (rising along +x): normal (sin 20°, 0, cos 20°), the sagittal direction Nx
    along the slope."""
    a = math.radians(20.0)
    normal = (math.sin(a), 0.0, math.cos(a))
    return Task(
        "ramp20",
        {
            "rleg": contact((0.0, -0.08, 0.0), normal=normal, friction=mu),
            "lleg": contact((0.0, 0.08, 0.0), normal=normal, friction=mu),
        },
    )


@pytest.mark.parametrize(
    ("mu", "friction", "feasible"),
    [
        (0.45, "inscribed", False),  # 0.45 / √2 = 0.318 < tan 20° = 0.364: the pyramid inside the cone is too small
        (0.45, "paper", True),  # eq. 14 as written: 0.45 > 0.364
        (0.55, "inscribed", True),  # 0.55 / √2 = 0.389 > 0.364
    ],
)
def test_friction_limited_stance_on_a_slope(mu: float, friction: str, feasible: bool) -> None:
    """The total contact force must be M g ẑ (nothing else pushes). In the slope's frame its normal part is
    W cos 20° = 276.55 N and its part along Nx is -W sin 20° = -100.66 N (it points downhill-to-uphill against
    gravity's slope component): a ratio tan 20° = 0.3640 that no distribution over the two feet can lower, since
    both share the frame (no lateral force helps along Nx). The "inscribed" model bounds |F·Nx| by μ/√2 · fn,
    "paper" by μ · fn: the stance exists iff tan 20° ≤ k μ."""
    sol = _solve(_ramp(mu), friction)
    assert sol.success == feasible, sol.status
    if not feasible:
        assert sol.status == "Infeasible_Problem_Detected"
        return
    a = math.radians(20.0)
    nx, nz = np.array([math.cos(a), 0.0, -math.sin(a)]), np.array([math.sin(a), 0.0, math.cos(a)])
    total = sol.limbs["rleg"].force + sol.limbs["lleg"].force
    assert total == pytest.approx([0.0, 0.0, 294.3], abs=1e-5)
    assert total @ nz == pytest.approx(276.55, abs=0.01) and total @ nx == pytest.approx(-100.66, abs=0.01)
    k = 1.0 / math.sqrt(2.0) if friction == "inscribed" else 1.0
    for n in ("rleg", "lleg"):
        f = sol.limbs[n].force
        assert abs(f @ nx) <= k * mu * (f @ nz) + 1e-6
