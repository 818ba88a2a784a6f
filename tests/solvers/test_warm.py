"""Iteration counts (deterministic at fixed seeds) and the warm-start path with IPOPT's multipliers."""

from __future__ import annotations

import numpy as np
import pytest

import solvers.ipopt as ipopt_module
from solvers import MolEnvError, PostureProblem, Solution, Task, canonical_task, canonical_task_names, contact
from solvers.problem import nlp_layout

RANDOM_STARTS = 20
MAX_MEDIAN_ITERATIONS = 32  # variant II from random starts (43–68 with the old ±1 bounds on unit vectors)
MAX_WARM_NEIGHBOUR_ITERATIONS = 6


def neighbour(task: Task, dx: float = 0.02) -> Task:
    """`task` with its first contact moved by `dx` [m] along the contact surface's Nx."""
    name = next(n for n, lt in task.limbs.items() if lt.mode == "contact")
    lt = task.limbs[name]
    limbs = dict(task.limbs)
    limbs[name] = contact(lt.point + dx * lt.frame[0], lt.frame[2], lt.frame[0], lt.friction, lt.contact_type)
    return Task(f"{task.name} {name} +{dx} m", limbs)


@pytest.mark.parametrize("task", canonical_task_names())
def test_median_iterations_from_random_starts(robot, task):
    problem = PostureProblem(robot, canonical_task(task), variant="II")
    sols = [problem.solve(seed=s) for s in range(RANDOM_STARTS)]
    assert all(s.success for s in sols)
    assert np.median([s.iterations for s in sols]) <= MAX_MEDIAN_ITERATIONS


@pytest.mark.parametrize("task", canonical_task_names())
def test_warm_started_neighbour_takes_few_iterations(robot, solutions, task):
    problem = PostureProblem(robot, canonical_task(task), variant="II")
    sol = problem.solve(task=neighbour(canonical_task(task)), init=solutions[(task, "II")])
    assert sol.success, sol.status
    assert sol.start == "warm" and sol.stages[0]["start"] == "warm"
    assert sol.iterations <= MAX_WARM_NEIGHBOUR_ITERATIONS


def test_solve_leaves_the_problem_unchanged(robot):
    base = canonical_task("quadruped_sym")
    problem = PostureProblem(robot, base, variant="II")
    before = problem.solve(seed=0)
    other = neighbour(base, 0.05)
    moved = problem.solve(task=other, seed=0)
    assert problem.task is base
    assert np.allclose(moved.limbs["rleg"].joints[2], other.limbs["rleg"].point, atol=1e-6)
    again = problem.solve(seed=0)  # the build task, not the last one solved
    assert np.allclose(again.limbs["rleg"].joints[2], base.limbs["rleg"].point, atol=1e-6)
    assert again.objective == pytest.approx(before.objective, abs=1e-9) and again.iterations == before.iterations


def test_a_warm_solve_leaves_the_problem_unchanged(robot, solutions):
    """The warm instance is built on first use; afterwards cold solves repeat bit for bit."""
    problem = PostureProblem(robot, canonical_task("standing"), variant="III")
    before = problem.solve(seed=3)
    warm = problem.solve(task=neighbour(canonical_task("standing")), init=solutions[("standing", "III")])
    assert warm.start == "warm"
    after = problem.solve(seed=3)
    assert after.objective == before.objective and after.iterations == before.iterations
    np.testing.assert_array_equal(after.x, before.x)
    assert problem.task.name == "standing"


def test_warm_up_builds_the_first_use_instances_and_changes_no_result(robot, solutions):
    """`warm_up` builds each stage's warm instance and merit function now; a warm solve then gives the same
    numbers, bit for bit, as on a problem that built them on first use."""
    task, init = neighbour(canonical_task("standing")), solutions[("standing", "III")]
    lazy = PostureProblem(robot, canonical_task("standing"), variant="III")
    assert all(st.warm_solver is None and st.fg is None and st.merit_fn is None for st in lazy.stages)
    eager = PostureProblem(robot, canonical_task("standing"), variant="III")
    assert eager.warm_up() is eager
    assert all(st.warm_solver is not None and st.fg is not None and st.merit_fn is not None for st in eager.stages)
    built = [st.warm_solver for st in eager.stages]
    a, b = lazy.solve(task=task, init=init), eager.solve(task=task, init=init)
    assert [st.warm_solver for st in eager.stages] == built  # nothing rebuilt on the solve
    assert a.start == b.start == "warm" and a.iterations == b.iterations
    np.testing.assert_array_equal(a.x, b.x)


def test_multipliers_survive_json_and_primal_only_is_cold(robot, solutions):
    task = canonical_task("stairs_walls")
    problem = PostureProblem(robot, task, variant="II")
    sol = solutions[("stairs_walls", "II")]
    loaded = Solution.from_json(sol.to_json(warm_start=True))
    assert np.array_equal(loaded.lam_g, sol.lam_g) and loaded.nlp_layout == nlp_layout(problem.nlp)
    assert "warm_start" not in Solution.from_json(sol.to_json()).to_dict(warm_start=True)
    warm = problem.solve(task=neighbour(task), init=loaded)
    assert warm.start == "warm" and warm.iterations == problem.solve(task=neighbour(task), init=sol).iterations
    primal = Solution.from_json(sol.to_json())
    cold = problem.solve(task=neighbour(task), init=primal)
    assert cold.success and cold.start == "cold"


def test_flat_array_with_multipliers(robot, solutions):
    sol = solutions[("quadruped_sym", "II")]
    problem = PostureProblem(robot, canonical_task("quadruped_sym"), variant="II")
    warm = problem.solve(init=sol.x, init_multipliers={"lam_g": sol.lam_g, "lam_x": sol.lam_x})
    assert warm.start == "warm" and warm.iterations == 0
    assert problem.solve(init=sol.x).start == "cold"
    with pytest.raises(MolEnvError, match="lam_g"):
        problem.solve(init=sol.x, init_multipliers={"lam_g": sol.lam_g[:-1], "lam_x": sol.lam_x})
    with pytest.raises(MolEnvError, match="flat-array"):
        problem.solve(init="random", init_multipliers={"lam_g": sol.lam_g, "lam_x": sol.lam_x})


def test_variant_III_init_with_axes_starts_at_stage_I(robot, solutions):
    task = canonical_task("pick_object")
    problem = PostureProblem(robot, task, variant="III")
    sol = solutions[("pick_object", "III")]
    for init in (sol, sol.x):
        warm = problem.solve(task=neighbour(task), init=init)
        assert warm.success, warm.status
        assert [s["joint_limits"] for s in warm.stages] == [True]
    assert problem.solve(init=sol).start == "warm"
    from_II = problem.solve(init=solutions[("pick_object", "II")])  # no axes: stage II, then stage I
    assert [s["joint_limits"] for s in from_II.stages] == [False, True]


def test_failed_warm_start_falls_back_to_cold(robot, solutions, monkeypatch):
    monkeypatch.setattr(ipopt_module, "WARM_IPOPT", {**ipopt_module.WARM_IPOPT, "max_iter": 0})
    task = canonical_task("quadruped_asym")
    problem = PostureProblem(robot, task, variant="II")
    sol = problem.solve(task=neighbour(task), init=solutions[("quadruped_asym", "II")])
    assert sol.success, sol.status
    assert sol.start == "warm_fallback"
    assert sol.stages[0]["warm_attempt"]["status"] == "Maximum_Iterations_Exceeded"
