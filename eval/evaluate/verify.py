"""The PyBullet hold rate of an evaluation's final postures (`eval.verify.verify_solution`, about 1.5 s each).

Per method, the successful solves among the first `n` tasks (in task order, so every method is checked on the
same tasks) are verified in a spawn-context process pool; `hold_rate` = passed / verified.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any


def _verify(solution: dict[str, Any]) -> bool:
    from eval.verify import verify_solution
    from solvers.solution import Solution

    return bool(verify_solution(Solution.from_dict(solution)).passed)


def hold_rates(
    records: Sequence[Mapping[str, Any]],
    methods: Sequence[str],
    n: int,
    workers: int | None = None,
    progress: bool = True,
) -> dict[str, dict[str, Any]]:
    """{method: {"hold_rate", "hold_verified", "hold_passed"}} over the first `n` tasks of `records` (results of
    `solve_many` with keep=("solution",) and "key"/"method" fields)."""
    import multiprocessing as mp
    import os
    from concurrent.futures import ProcessPoolExecutor

    from tqdm.auto import tqdm

    keys = list(dict.fromkeys(r["key"] for r in records))[:n]
    chosen = [(r["method"], r) for r in records if r["key"] in set(keys) and r["success"] and r.get("solution")]
    if not chosen:
        return {}
    n_workers = min(workers or os.cpu_count() or 1, len(chosen))
    with ProcessPoolExecutor(max_workers=n_workers, mp_context=mp.get_context("spawn")) as pool:
        passed = list(
            tqdm(
                pool.map(_verify, [r["solution"] for _, r in chosen]),
                total=len(chosen),
                disable=not progress,
                desc="verify",
                unit="posture",
            )
        )
    out: dict[str, dict[str, Any]] = {}
    for m in methods:
        mine = [ok for (method, _), ok in zip(chosen, passed, strict=True) if method == m]
        if mine:
            out[m] = {"hold_rate": sum(mine) / len(mine), "hold_verified": len(mine), "hold_passed": int(sum(mine))}
    return out
