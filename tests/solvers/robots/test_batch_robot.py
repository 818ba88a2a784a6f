"""`SolveJob.robot`: a batch job solves on the robot it names (a catalog name or a URDF path), checked before any
work."""

from __future__ import annotations

import pytest

from solvers import PostureProblem, canonical_task
from solvers.batch import SolveJob, check_jobs, solve_many
from solvers.errors import InvalidJobError
from solvers.robots import load_robot

pytest.importorskip("pinocchio")


def test_an_unknown_robot_is_refused_before_any_solve():
    jobs = [SolveJob.make("a", canonical_task("standing"), "III", 0, robot="no_such_robot")]
    with pytest.raises(InvalidJobError, match="job 'a': robot 'no_such_robot'"):
        check_jobs(jobs)


def test_a_job_solves_on_its_robot():
    g1 = load_robot("g1")
    task = canonical_task("standing", g1)
    (g1_rec,) = solve_many([SolveJob.make("g1", task, "III", 0, robot="g1")], backend="serial", progress=False)
    assert g1_rec["success"]
    direct = PostureProblem(g1, task, "III").solve(seed=0)
    assert g1_rec["objective"] == pytest.approx(direct.objective, rel=1e-12)
    assert g1_rec["iterations"] == direct.iterations
    # the same task on coman is another problem: another optimum (or no solution)
    (coman_rec,) = solve_many([SolveJob.make("c", task, "III", 0)], backend="serial", progress=False)
    assert coman_rec["objective"] != g1_rec["objective"]
