"""The joint-space model against the vector model, in one process, on the six canonical tasks (not the study).

    python -m eval.bench.compare_models --trials 30 --variants II III --json out/compare_models.json
    python -m eval.bench.compare_models --trials 30 --no-torques     # Q_tau = 0, Q_F = 1

Trial k solves random start k (seed k) of each model's own start distribution, alternating which model goes
first, so that the load of a shared machine hits both alike. Same robot, tasks, weights, IPOPT options and
runner. Per task and variant it prints:

* success: the share of successful solves, per model;
* best: the best objective each model found (normalised), and their difference;
* at best: the share of starts that reach the best objective either model found (within `--tol`);
* iterations and IPOPT's own wall time (`t_wall_total`, summed over stages) [ms]: median and p90 per model, and
  the ratio joint / vector of the medians and of the p90s.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from solvers import ObjectiveWeights, canonical_task, canonical_task_names, coman, make_problem
from solvers.solution import Solution

MODELS = ("vector", "joint")


def ipopt_time_s(sol: Solution) -> float:
    """IPOPT's own wall time [s], summed over the stages that ran."""
    return float(sum(s.get("ipopt_time_s", math.nan) for s in sol.stages))


def run(trials: int, variants: list[str], tasks: list[str], tol: float, no_torques: bool = False) -> dict[str, Any]:
    """Both models on `tasks` × `variants`, `trials` random starts each; `no_torques`: Q_tau = 0, Q_F = 1."""
    robot = coman()
    weights = ObjectiveWeights(torque=0.0, force=1.0) if no_torques else ObjectiveWeights()
    out: dict[str, Any] = {"trials": trials, "tol": tol, "weights": weights.to_dict(), "rows": []}
    for variant in variants:
        for name in tasks:
            task = canonical_task(name)
            problems = {m: make_problem(robot, task, variant, model=m, weights=weights) for m in MODELS}
            sols: dict[str, list[Solution]] = {m: [] for m in MODELS}
            for k in range(trials):
                for m in MODELS if k % 2 == 0 else MODELS[::-1]:
                    sols[m].append(problems[m].solve(seed=k))
            out["rows"].append(summary(name, variant, sols, tol))
    return out


def summary(name: str, variant: str, sols: dict[str, list[Solution]], tol: float) -> dict[str, Any]:
    row: dict[str, Any] = {"task": name, "variant": variant}
    best = {m: min((s.objective for s in sols[m] if s.success), default=math.nan) for m in MODELS}
    overall = np.nanmin([best[m] for m in MODELS])
    for m in MODELS:
        ok = [s for s in sols[m] if s.success]
        its = np.array([s.iterations for s in ok], dtype=float)
        ts = np.array([ipopt_time_s(s) for s in ok]) * 1e3
        row[m] = {
            "success": len(ok) / len(sols[m]),
            "best": best[m],
            "at_best": sum(abs(s.objective - overall) <= tol for s in ok) / len(sols[m]),
            "objectives": sorted({round(s.objective, 5) for s in ok}),
            "trial_objectives": [s.objective if s.success else None for s in sols[m]],
            "iterations_median": float(np.median(its)) if ok else math.nan,
            "iterations_p90": float(np.percentile(its, 90)) if ok else math.nan,
            "time_ms_median": float(np.median(ts)) if ok else math.nan,
            "time_ms_p90": float(np.percentile(ts, 90)) if ok else math.nan,
        }
    j, v = row["joint"], row["vector"]
    row["best_diff"] = best["joint"] - best["vector"]
    row["time_ratio_median"] = j["time_ms_median"] / v["time_ms_median"]
    row["time_ratio_p90"] = j["time_ms_p90"] / v["time_ms_p90"]
    row["iter_ratio_median"] = j["iterations_median"] / v["iterations_median"]
    return row


def table(result: dict[str, Any]) -> str:
    lines = [
        "| task | var | success v / j | best v / j (diff) | at best v / j | iters v / j | "
        "median [ms] v / j | p90 [ms] v / j | time ratio median / p90 |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in result["rows"]:
        v, j = r["vector"], r["joint"]
        lines.append(
            f"| {r['task']} | {r['variant']} | {v['success']:.0%} / {j['success']:.0%} | "
            f"{v['best']:.6f} / {j['best']:.6f} ({r['best_diff']:+.1e}) | {v['at_best']:.0%} / {j['at_best']:.0%} | "
            f"{v['iterations_median']:.0f} / {j['iterations_median']:.0f} | "
            f"{v['time_ms_median']:.1f} / {j['time_ms_median']:.1f} | "
            f"{v['time_ms_p90']:.1f} / {j['time_ms_p90']:.1f} | "
            f"{r['time_ratio_median']:.2f} / {r['time_ratio_p90']:.2f} |"
        )
    for variant in sorted({r["variant"] for r in result["rows"]}):
        rows = [r for r in result["rows"] if r["variant"] == variant]
        med = np.median([r["time_ratio_median"] for r in rows])
        p90 = np.median([r["time_ratio_p90"] for r in rows])
        its = np.median([r["iter_ratio_median"] for r in rows])
        lines.append(
            f"\nvariant {variant}, median over the tasks of the ratios joint / vector: median time {med:.2f}, "
            f"p90 time {p90:.2f}, median iterations {its:.2f}"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=30)
    ap.add_argument("--variants", nargs="+", default=["II", "III"], choices=["I", "II", "III"])
    ap.add_argument("--tasks", nargs="+", default=list(canonical_task_names()))
    ap.add_argument("--tol", type=float, default=1e-5, help="objective tolerance of 'at best' (normalised)")
    ap.add_argument("--no-torques", action="store_true", help="Q_tau = 0, Q_F = 1 (the paper's 'w/o torques')")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    result = run(args.trials, args.variants, args.tasks, args.tol, args.no_torques)
    print(table(result))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
