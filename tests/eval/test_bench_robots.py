"""`eval.bench.robots`: several robots' random starts interleaved give each robot's own results; the ratios are
to the first robot."""

from __future__ import annotations

import pytest

from eval.bench.robots import bench_robots
from eval.bench.solve import bench_task
from solvers import canonical_task, coman
from solvers.robots import load_robot

pytest.importorskip("pinocchio")


def test_interleaved_robots_solve_as_each_alone():
    g1 = load_robot("g1")
    result = bench_robots([coman(), g1], ["single_support"], "III", trials=2, progress=False)
    rows = {r["robot"]: r for r in result.rows()}
    assert set(rows) == {"coman", "g1"}
    for robot in (coman(), g1):
        alone = bench_task(robot, canonical_task("single_support", robot), "III", 2, progress=False)
        mine = result.benches[(robot.name, "single_support")]
        assert mine.iterations == alone.iterations and mine.objectives == alone.objectives
    ratios = {r["robot"]: r for r in result.ratios()}
    assert ratios["coman"]["time_ratio"] == 1.0 and ratios["coman"]["iterations_ratio"] == 1.0
    its = {n: result.benches[(n, "single_support")].iterations for n in ("coman", "g1")}
    assert ratios["g1"]["iterations_ratio"] == pytest.approx(sum(its["g1"]) / sum(its["coman"]))  # medians of 2


def test_the_same_robot_twice_is_refused():
    with pytest.raises(ValueError, match="robots must differ"):
        bench_robots([coman(), coman()], ["standing"], "III", trials=1, progress=False)
