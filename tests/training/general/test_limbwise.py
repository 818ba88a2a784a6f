"""The layout-free representation: exact round trips on every family and on hand-made structures, documented
defaults where a layout lacks a block, and the task-frame shift checked against real solves."""

from __future__ import annotations

import numpy as np
import pytest

from solvers import PostureProblem, Task, build_posture_nlp, canonical_task, coman, contact
from solvers.errors import GuessUnavailableError
from solvers.ipopt import nlp_layout
from solvers.nlp.objective import ObjectiveWeights
from solvers.tasks.sampling import family_names
from training.general.limbwise import (
    UNIVERSAL,
    from_limbwise,
    from_task_frame,
    layout_map,
    to_limbwise,
    to_task_frame,
)
from training.general.structures import STRUCTURES, sample_structure

ROBOT = coman()


def _tasks() -> list[Task]:
    out = [canonical_task(f) for f in family_names()]
    return out + [sample_structure(s, np.random.default_rng(3)) for s in STRUCTURES]


@pytest.mark.parametrize("joint_limits", [False, True])
@pytest.mark.parametrize("task", _tasks(), ids=lambda t: t.name)
def test_round_trip_is_exact_on_every_structure(task, joint_limits):
    nlp = build_posture_nlp(ROBOT, task, joint_limits=joint_limits)
    rng = np.random.default_rng(0)
    x, lam_g, lam_x = (
        rng.normal(size=nlp.n_variables),
        rng.normal(size=nlp.n_constraints),
        rng.normal(size=nlp.n_variables),
    )
    lw = to_limbwise(nlp, x, lam_g, lam_x)
    assert lw.x.shape == (UNIVERSAL.n_x,) and lw.lam_g.shape == (UNIVERSAL.n_g,)
    assert lw.x_mask.sum() == nlp.n_variables and lw.g_mask.sum() == nlp.n_constraints  # every entry has a slot
    x0, g0, lx0 = from_limbwise(nlp, lw)
    np.testing.assert_array_equal(x0, x)
    np.testing.assert_array_equal(g0, lam_g)
    np.testing.assert_array_equal(lx0, lam_x)
    batch = to_limbwise(nlp, np.stack([x, 2 * x]), np.stack([lam_g, lam_g]), np.stack([lam_x, lam_x]))
    np.testing.assert_array_equal(from_limbwise(nlp, batch)[0][1], 2 * x)


def test_a_block_lands_in_its_limbs_slot_whatever_the_structure():
    """rarm.F is the same universal entries in stairs_walls (4 contacts) and in a feet + hand on a wall task."""
    a, b = canonical_task("stairs_walls"), sample_structure("wall_right", np.random.default_rng(0))
    for task in (a, b):
        nlp = build_posture_nlp(ROBOT, task, joint_limits=True)
        x = np.zeros(nlp.n_variables)
        nlp.variables.put(x, "rarm.F", np.array([1.0, 2.0, 3.0]))
        lw = to_limbwise(nlp, x, None, None)
        np.testing.assert_array_equal(lw.x[UNIVERSAL.variables["rarm.F"]], [1.0, 2.0, 3.0])
        assert lw.x.sum() == 6.0


def test_missing_blocks_get_the_documented_defaults():
    """Mapping a standing solution (free hands, no joint limits) into stairs_walls' joint-limited layout: the
    hands' forces and every multiplier the source lacks are 0, y1 is +y, and what both have is copied."""
    src = build_posture_nlp(ROBOT, canonical_task("standing"), joint_limits=False)
    dst = build_posture_nlp(ROBOT, canonical_task("stairs_walls"), joint_limits=True)
    rng = np.random.default_rng(1)
    x, lam_g = rng.normal(size=src.n_variables), rng.normal(size=src.n_constraints)
    x0, g0, lx0 = from_limbwise(dst, to_limbwise(src, x, lam_g, None))
    V, G = dst.variables, dst.constraints
    np.testing.assert_array_equal(V.get(x0, "rarm.F"), 0.0)
    np.testing.assert_array_equal(V.get(x0, "rleg.y1"), [0.0, 1.0, 0.0])
    np.testing.assert_array_equal(V.get(x0, "rleg.x1"), src.variables.get(x, "rleg.x1"))
    np.testing.assert_array_equal(G.get(g0, "rarm.friction"), 0.0)  # a free hand has no contact constraint
    np.testing.assert_array_equal(G.get(g0, "rleg.friction"), src.constraints.get(lam_g, "rleg.friction"))
    np.testing.assert_array_equal(G.get(g0, "rleg.middle"), 0.0)  # no joint limits in the source
    assert not lx0.any()


def test_single_point_contact_moment_has_two_rows():
    task = Task("one_hand", {"rarm": contact((0.2, -0.1, 0.0))})
    nlp = build_posture_nlp(ROBOT, task, joint_limits=False)
    assert nlp.constraints["static.moment"].stop - nlp.constraints["static.moment"].start == 2
    lw = to_limbwise(nlp, np.zeros(nlp.n_variables), np.arange(nlp.n_constraints, dtype=float), None)
    moment = UNIVERSAL.constraints["static.moment"]
    assert lw.g_mask[moment].tolist() == [True, True, False]


def test_a_layout_with_foreign_variables_is_unavailable():
    layout = {"variables": {"q": [0, 20]}, "constraints": {}}
    with pytest.raises(GuessUnavailableError, match="'q'"):
        layout_map(layout)


def test_task_frame_shift_matches_the_optimum_of_the_translated_task():
    """Solve a task and the same task translated by d from the same (translated) random start: the optima's
    limbwise forms agree in the task frame, and without the multiplier shift they would not."""
    task = sample_structure("wall_right", np.random.default_rng(5))
    d_m = np.array([0.3, -0.2, 0.1])
    moved = Task("moved", {n: _moved(lt, d_m) for n, lt in task.limbs.items()})
    problem = PostureProblem(ROBOT, task, variant="III")
    a, b = problem.solve(task=task, seed=2), problem.solve(task=moved, seed=2)
    d = d_m / ROBOT.height
    alpha = np.asarray(ObjectiveWeights().alpha) * ObjectiveWeights().linear  # the objective's -α·b moves by -α·d
    assert a.success and b.success and abs(a.objective - alpha @ d - b.objective) < 1e-7
    layout = nlp_layout(problem.stages[-1].nlp)
    la, lb = (to_limbwise(layout, s.x, s.lam_g, s.lam_x) for s in (a, b))
    fa, fb = to_task_frame(la, np.zeros(3)), to_task_frame(lb, d)
    np.testing.assert_allclose(fb.x, fa.x, atol=1e-3)  # two IPOPT runs to tol 1e-8: 1e-4 apart
    np.testing.assert_allclose(fb.lam_g, fa.lam_g, atol=1e-4)
    force = UNIVERSAL.constraints["static.force"]
    assert np.max(np.abs(lb.lam_g[force] - la.lam_g[force])) > 1e-3  # the shift is not a no-op here
    back = from_task_frame(fb, d)
    np.testing.assert_allclose(back.lam_g, lb.lam_g, atol=1e-12)


def _moved(lt, d):
    if lt.mode == "free":
        return lt
    from dataclasses import replace

    return replace(lt, target=tuple(float(v) for v in lt.point + d))
