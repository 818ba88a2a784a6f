"""The wall time of the public call a user makes, `problem.solve(...)`, and its parts, measured the same way by
`mol-env evaluate --wall` (`eval.evaluate.run.wall_times`) and `mol-env bench wall` (`eval.bench.wall`)."""

from __future__ import annotations

import time
from typing import Any

from solvers.problem import PostureProblem
from solvers.solution import LazyLimbs, Solution


def timed_solve(problem: PostureProblem, **kwargs: Any) -> tuple[Solution, float]:
    """`problem.solve(**kwargs)` and its wall time [s] (`time.perf_counter` around the call)."""
    t0 = time.perf_counter()
    sol = problem.solve(**kwargs)
    return sol, time.perf_counter() - t0


def call_parts(sol: Solution, wall_s: float) -> dict[str, float]:
    """The call's wall time [s] and its parts from `Solution.timings`: plan (the starts: the provider's
    prediction and the merit selection), stages (the IPOPT runs with the Python around them) and assembly (the
    rest of the call: building the `Solution`); and "limbs_s", the first read of its limbs after the call (they
    are worked out then, `solvers.solution.LazyLimbs`: what a caller that reads them pays beside the call; 0 when
    they were already there)."""
    t = sol.timings or {}
    plan, stages = t["plan_s"], t["stages_s"]
    t0 = time.perf_counter()
    if isinstance(sol.limbs, LazyLimbs) and not sol.limbs.assembled:
        len(sol.limbs)
    limbs_s = time.perf_counter() - t0
    return {
        "wall_s": wall_s,
        "plan_s": plan,
        "predict_s": t.get("predict_s", 0.0),
        "select_s": t.get("select_s", 0.0),
        "stages_s": stages,
        "assemble_s": wall_s - plan - stages,
        "limbs_s": limbs_s,
    }
