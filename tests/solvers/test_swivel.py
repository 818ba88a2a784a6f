"""`solvers.vector.swivel`: a limb bent the wrong way turned about its root-end line before variant III's
joint-limited stage (the Talos's pick_object, whose stage-II right elbow is 1.27 rad past its range)."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

import solvers.vector.swivel as swivel
from solvers import PostureProblem, canonical_task
from solvers.errors import MolEnvError
from solvers.ipopt import violations
from solvers.robots.catalog import load_robot
from solvers.robots.kinematics import root_and_middle_angles
from solvers.robots.model import LIMB_NAMES
from solvers.vector.swivel import turn_into_range
from solvers.vectors import cross3
from tests.robot_solutions import boxed_talos

EQ_TOL = 1e-7


@pytest.fixture(scope="module")
def talos_start():
    """The Talos's pick_object at seed 0 with its shoulders boxed as before (`boxed_talos`: its stage-II optimum
    reads the right elbow 1.27 rad past its range, the case the swivel turn is for; read in yaw-roll-yaw, the
    middle axis of the other sign fits it): (variant III problem, stage II's optimum in stage I's layout, p)."""
    robot = boxed_talos().model
    pb = PostureProblem(robot, canonical_task("pick_object", robot), "III")
    stage_two = PostureProblem(robot, pb.task, "II").solve(seed=0)
    assert stage_two.success
    nlp = pb.stages[1].nlp
    return pb, pb.formulation.from_solution(nlp, robot, stage_two, True), pb.parameters()


@pytest.fixture(scope="module")
def talos_pick():
    """The Talos's pick_object at seed 0, shoulders in yaw-roll-yaw: (variant III problem, its joint-limited stage,
    stage II's optimum in that stage's layout, p)."""
    robot = load_robot("talos")
    pb = PostureProblem(robot, canonical_task("pick_object", robot), "III")
    stage_two = PostureProblem(robot, pb.task, "II").solve(seed=0)
    stage = pb.stages[1]
    return pb, stage, pb.formulation.from_solution(stage.nlp, robot, stage_two, True), pb.parameters()


def end_points(pb: PostureProblem, x: np.ndarray) -> dict[str, np.ndarray]:
    """Each limb's end effector [normalised by H] of the vector `x` of the joint-limited stage."""
    V, H = pb.stages[1].nlp.variables, pb.robot.height
    frame = np.stack([V.get(x, f"e{i}") for i in (1, 2, 3)])
    out = {}
    for n in LIMB_NAMES:
        limb = pb.robot.limbs[n]
        root = V.get(x, "b") + np.asarray(limb.root_offset) @ frame / H
        out[n] = root + limb.upper.length / H * V.get(x, f"{n}.x1") + limb.lower.length / H * V.get(x, f"{n}.x2")
    return out


def middle_angle(pb: PostureProblem, x: np.ndarray, n: str) -> float:
    V = pb.stages[1].nlp.variables
    frame = np.stack([V.get(x, f"e{i}") for i in (1, 2, 3)])
    angles = root_and_middle_angles(frame, *(V.get(x, f"{n}.{b}") for b in ("x1", "y1", "x2")))
    return angles["middle"]


def equality_violation(pb: PostureProblem, x: np.ndarray, p: np.ndarray) -> float:
    stage = pb.stages[1]
    _, viol = violations(stage, x, p)
    return float(viol[np.flatnonzero(stage.nlp.lbg == stage.nlp.ubg)].max())


def test_the_wrong_elbow_is_turned_into_range_with_every_target_and_balance_kept(talos_start):
    pb, x, p = talos_start
    elbow = pb.robot.limbs["rarm"].middle
    assert middle_angle(pb, x, "rarm") > elbow.upper + 1.0  # stage II's elbow, bent the wrong way
    turned, turns = turn_into_range(pb.stages[1].nlp, pb.robot, x, p)
    assert [t.limb for t in turns] == ["rarm"]
    assert elbow.lower <= middle_angle(pb, turned, "rarm") <= elbow.upper
    assert turns[0].middle_after == pytest.approx(-turns[0].middle_before, abs=1e-9)
    assert turns[0].root_excess_after < turns[0].root_excess_before + 1.27  # less out of range in all
    before, after = end_points(pb, x), end_points(pb, turned)
    for n in LIMB_NAMES:
        assert after[n] == pytest.approx(before[n], abs=1e-12), n
    assert equality_violation(pb, x, p) <= EQ_TOL  # stage II's optimum holds every equality of stage I ...
    assert equality_violation(pb, turned, p) <= EQ_TOL  # ... and so does the turned start (wrenches re-balanced)
    V = pb.stages[1].nlp.variables
    for n in ("rleg", "lleg", "larm"):  # the other limbs are left alone
        assert np.array_equal(V.get(turned, f"{n}.x1"), V.get(x, f"{n}.x1"))


def test_a_turn_about_the_wrong_axis_moves_the_hand_off_its_target(talos_start, monkeypatch):
    pb, x, p = talos_start

    def about_the_upper_arm(v, u, phi, _rotate=swivel._rotate):
        return _rotate(v, np.array([0.0, 0.0, 1.0]), phi)  # a planted bug: not the root-end line

    monkeypatch.setattr(swivel, "_rotate", about_the_upper_arm)
    turned, turns = turn_into_range(pb.stages[1].nlp, pb.robot, x, p)
    assert turns
    assert np.abs(end_points(pb, turned)["rarm"] - end_points(pb, x)["rarm"]).max() > 1e-3
    assert equality_violation(pb, turned, p) > 1e-3


def test_without_the_rebalance_the_moved_masses_leave_the_statics_unbalanced(talos_start, monkeypatch):
    pb, x, p = talos_start
    monkeypatch.setattr(swivel, "project_wrenches", lambda nlp, x, p: x)
    turned, _ = turn_into_range(pb.stages[1].nlp, pb.robot, x, p)
    assert equality_violation(pb, turned, p) > 1e-6


def test_limbs_in_range_or_barely_out_are_left_alone():
    robot = load_robot("coman")
    pb = PostureProblem(robot, canonical_task("standing"), "III")
    sol = pb.solve(seed=0)
    assert sol.success
    nlp, p = pb.stages[1].nlp, pb.parameters()
    same, turns = turn_into_range(nlp, robot, sol.x, p)  # a joint-limited optimum: every angle in range
    assert turns == [] and np.array_equal(same, sol.x)
    limb, frame = robot.limbs["rarm"], np.eye(3)
    x1, y1 = np.array([0.0, 0.0, -1.0]), np.array([0.0, 1.0, 0.0])  # z1 = x1 × y1 = e1
    for past, turned in ((0.05, False), (0.3, True)):  # the elbow past its upper bound by `past` [rad]
        bend = limb.middle.upper + past
        x2 = np.array([-np.sin(bend), 0.0, -np.cos(bend)])  # sin = -x2·z1, cos = x1·x2
        assert root_and_middle_angles(frame, x1, y1, x2)["middle"] == pytest.approx(bend)
        turn, *_ = swivel.turn_limb(frame, x1, x2, y1, limb)
        assert (turn is not None) is turned, past


def test_variant_three_solves_the_talos_pick_object_at_seed_zero_with_the_turn_only(talos_start):
    pb, _, _ = talos_start
    sol = pb.solve(seed=0)
    assert sol.success, sol.status
    assert sol.stages[1]["iterations"] < 100  # 31-58 over 30 seeds (docs/benchmarks.md); 250+ without the turn
    off = PostureProblem(pb.robot, pb.task, "III", limb_turn=None)
    assert off.limb_turn is None
    assert off.solve(seed=0).stages[1]["iterations"] > sol.stages[1]["iterations"]


def test_limb_turn_is_checked_and_the_joint_model_has_none():
    robot = load_robot("coman")
    with pytest.raises(MolEnvError, match="limb_turn"):
        PostureProblem(robot, canonical_task("standing"), "III", limb_turn="sideways")
    assert PostureProblem(robot, canonical_task("standing"), "III", model="joint").solve(seed=0).success


def test_proper_root_limbs_are_placed_in_range_with_every_target_and_balance_kept():
    """The Talos read in its own yaw-roll-yaw: stage II's free left arm points up (out of its arm_2 range) and is
    put inside its ranges; the reaching right arm, its arm_1 out of range, is turned about its root-end line to
    less excess with its hand on the target; every equality of stage I still holds."""
    robot = load_robot("talos")
    pb = PostureProblem(robot, canonical_task("pick_object", robot), "III")
    stage_two = PostureProblem(robot, pb.task, "II").solve(seed=0)
    nlp, p = pb.stages[1].nlp, pb.parameters()
    x = pb.formulation.from_solution(nlp, robot, stage_two, True)
    turned, turns = turn_into_range(nlp, robot, x, p)
    by_limb = {t.limb: t for t in turns}
    assert set(by_limb) == {"rarm", "larm"}
    assert by_limb["larm"].root_excess_before > 0.05 and by_limb["larm"].root_excess_after == 0.0
    assert by_limb["rarm"].root_excess_after < by_limb["rarm"].root_excess_before - 0.5
    V = nlp.variables
    frame = np.stack([V.get(turned, f"e{i}") for i in (1, 2, 3)])
    angles = root_and_middle_angles(
        frame, *(V.get(turned, f"larm.{b}") for b in ("x1", "y1", "x2")), robot.limbs["larm"].root
    )
    assert all(r.lower + 0.09 < angles[k] < r.upper - 0.09 for k, r in robot.limbs["larm"].ranges.items())
    before, after = end_points(pb, x), end_points(pb, turned)
    for n in ("rleg", "lleg", "rarm"):  # the limbs with a task keep their end points
        assert after[n] == pytest.approx(before[n], abs=1e-12), n
    assert equality_violation(pb, turned, p) <= EQ_TOL


def test_proper_candidates_are_the_near_least_local_minima_least_first():
    """`_proper_candidates`: local minima of the excess over the circular grid within `PROPER_TIE` of the least,
    the least first, 0.2 rad apart, at most `PROPER_CANDIDATES`; a minimum further above the least is not one."""
    phi = (np.arange(360) - 179) * (2 * np.pi / 360)
    excess = 1.0 + 0.5 * np.cos(2 * phi)  # minima at ±π/2, 0.5 each
    excess[np.argmin(np.abs(phi - 1.0))] = 0.45  # a sharp local minimum at φ = 1: the least
    excess[np.argmin(np.abs(phi + 2.5))] = 0.9  # a local minimum 0.45 above the least: out
    picks = swivel._proper_candidates(phi, excess)
    assert phi[picks[0]] == pytest.approx(1.0, abs=0.01)
    assert sorted(round(float(phi[i]), 2) for i in picks[1:]) == pytest.approx([-1.57, 1.57], abs=0.02)
    flat = np.zeros(360)  # every turn in range: the nearest to φ = 0, then others 0.2 rad apart, four at most
    picks = swivel._proper_candidates(phi, flat)
    assert len(picks) == swivel.PROPER_CANDIDATES and abs(phi[picks[0]]) < 0.02


def test_a_proper_limb_with_a_task_takes_the_best_scored_of_its_candidate_turns(talos_pick):
    """The Talos's pick_object at seed 0, shoulders in yaw-roll-yaw: the reaching right arm's candidate turns leave
    its ranges about equally (within `PROPER_TIE`) but start stage I at different merits; with the stage's merit as
    the score the turn taken is the candidate of the least merit, not the least excess (stage I from it: 61 against
    153 iterations, docs/robots-proper-euler.md), and the hand stays on its target."""
    from solvers.ipopt import merit

    pb, stage, x, p = talos_pick
    nlp, robot = stage.nlp, pb.robot
    plain, plain_turns = turn_into_range(nlp, robot, x, p)
    scored, scored_turns = turn_into_range(nlp, robot, x, p, score=lambda y: merit(stage, y, p))
    arm = {t.limb: t for t in plain_turns}["rarm"], {t.limb: t for t in scored_turns}["rarm"]
    assert arm[0].angle != pytest.approx(arm[1].angle, abs=0.1)  # another turn was taken
    assert arm[1].root_excess_after <= arm[0].root_excess_after + swivel.PROPER_TIE
    assert merit(stage, scored, p) < merit(stage, plain, p) - 0.1
    assert end_points(pb, scored)["rarm"] == pytest.approx(end_points(pb, x)["rarm"], abs=1e-12)
    assert equality_violation(pb, scored, p) <= EQ_TOL


def test_the_limb_turn_example_hands_the_stages_score_on():
    """examples/limb_turn.py records the turned limbs by wrapping `turn_into_range`: its wrapper takes the
    `score` `PostureProblem` passes and hands it on, so the Talos's pick_object at seed 0 solves as unwrapped."""
    path = Path(__file__).resolve().parents[2] / "examples" / "limb_turn.py"
    spec = importlib.util.spec_from_file_location("limb_turn_example", path)
    assert spec is not None and spec.loader is not None
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    robot = load_robot("talos")
    task = canonical_task("pick_object", robot)
    (row,) = example.run_mode(robot, task, "nearest", 1)
    sol = PostureProblem(robot, task, "III").solve(seed=0)
    assert sorted(row["turned"]) == ["larm", "rarm"]
    assert (row["ok"], row["it"], row["obj"]) == (sol.success, sol.iterations, sol.objective)


def test_a_candidate_turn_scored_nan_is_not_taken(talos_pick):
    """`merit` is NaN where g is not finite: the Talos's reaching arm in pick_object (seed 0), its least-excess
    candidate scored NaN, takes the other candidate; every candidate NaN, the least excess as without a score."""
    from solvers.ipopt import merit

    pb, stage, x, p = talos_pick
    nlp, robot = stage.nlp, pb.robot
    plain, plain_turns = turn_into_range(nlp, robot, x, p)
    least = nlp.variables.get(plain, "rarm.x1").copy()

    def nan_at_least(y: np.ndarray) -> float:
        return math.nan if np.allclose(nlp.variables.get(y, "rarm.x1"), least) else merit(stage, y, p)

    angle = {t.limb: t.angle for t in plain_turns}["rarm"]
    _, turns = turn_into_range(nlp, robot, x, p, score=nan_at_least)
    assert {t.limb: t.angle for t in turns}["rarm"] != pytest.approx(angle, abs=0.1)
    _, turns = turn_into_range(nlp, robot, x, p, score=lambda y: math.nan)
    assert {t.limb: t.angle for t in turns}["rarm"] == angle


def test_proper_candidates_read_the_grid_as_a_circle():
    """φ = 180° and -178° are 2° apart across the grid's wrap: of two minima there only the least is a candidate."""
    phi = (np.arange(360) - 179) * (2 * np.pi / 360)
    excess = np.ones(360)
    excess[359], excess[1] = 0.5, 0.55  # φ = 180° and -178°
    assert swivel._proper_candidates(phi, excess) == [359]


def test_a_limb_score_reads_the_vector_as_turn_into_range_writes_it(talos_pick):
    """`_limb_score` scores a copy of `x` with the limb's x1, x2, y1 and its root frame's z1 = x1 × y1 in place
    (so a turn is scored as `turn_into_range` writes it), the rest of `x` as it was."""
    _, stage, x, _ = talos_pick
    V, x = stage.nlp.variables, x.copy()
    u = np.array([0.0, 0.6, 0.8])
    X1, X2, Y1 = (swivel._rotate(V.get(x, f"rarm.{b}"), u, np.array([0.7]))[0] for b in ("x1", "x2", "y1"))
    seen: list[np.ndarray] = []
    assert swivel._limb_score(V, x.copy(), "rarm", lambda y: seen.append(y) or 2.5)(X1, X2, Y1) == 2.5
    for name, v in (("x1", X1), ("x2", X2), ("y1", Y1), ("z1", cross3(X1, Y1))):
        assert V.get(seen[0], f"rarm.{name}") == pytest.approx(v, abs=1e-15), name
        V.put(x, f"rarm.{name}", v)
    assert np.array_equal(seen[0], x)
