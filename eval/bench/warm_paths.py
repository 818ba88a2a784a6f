"""Solver paths for warm starts, A/B in ONE process: IPOPT options, a feasible projection of the guess, JIT.

    python -m eval.bench.warm_paths --tasks 100 --ranges default held_out --refs 3 --json out/warm_paths.json
    python -m eval.bench.warm_paths --tasks 5 --floor --paths today,tuned --json out/warm_floor.json
    python -m eval.bench.warm_paths --ldl-shim --tasks 20 --paths shipped,shipped+ldl --refs 2  # solvers.linear.ldl

Per family and range setting, `--tasks` unseen tasks (`eval.evaluate.run.evaluation_tasks`, seed `--seed`; the
shipped model was trained on seed 0) are solved on variant III's joint-limited stage from the shipped network's
guess with its multipliers (`training.pretrained.learned_provider(robot).guesses(problem, task)[0]`), by every
path, the paths of one task in a shuffled order (the load of a shared machine hits all alike). A path is a set of
IPOPT options added to the warm instance's before this benchmark's change ("today": `solvers.ipopt.WARM_IPOPT`
without the MUMPS options; "shipped" is `WARM_IPOPT` itself), optionally with the guess projected
onto the equality constraints first (`solvers.vector.feasible.feasible_guess`, its time counted) and optionally
JIT-compiled NLP functions (`--jit`, needs a C compiler; the build time is reported). As in
`solvers.ipopt.run_stage`, a failed warm solve falls back on the cold instance (today's options, no multipliers)
from the same start, and both costs count.

Per path: success rate; best rate (the objective within `BEST_TOL` of the best known: the best over every path
and `--refs` random starts of variant III, as `mol-env evaluate`; "best_rel": within 1e-6 · max(1, |best|));
median and p90 of the wall time around the path [ms] (projection, IPOPT call(s), fallback), of IPOPT's own time, and of
the iterations; the fallback and retry rates (a retry: "shipped+ldl" after a failed solve tries the shipped MUMPS
instance before the cold one, as `solvers.ipopt.run_stage`); and against "today" (or "shipped" when "today" is
not run) the median and p90 of the per-task wall-time ratio and the ratio of the median wall times. The problems'
own solves (references, the neighbours' base solutions) use MUMPS on their warm instances, as before the LDLᵀ.
`--floor` instead times each path's warm instance started at today's optimum with its multipliers (0 iterations:
the fixed cost per call), `--floor-repeats` times per task.
`--neighbours 0.02` adds the `bench warm` case: each path re-solves the task with one target moved 2 cm from
today's solution of the task and its multipliers.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from eval.evaluate.run import BEST_TOL, SEED_STRIDE, evaluation_tasks
from solvers.atomic import write_text_atomic
from solvers.ipopt import JIT_OPTIONS, NLPSOL_OPTIONS, WARM_IPOPT, IpoptStage, call
from solvers.problem import PostureProblem
from solvers.robots.model import coman
from solvers.tasks.sampling import TaskSampler, family_names
from solvers.vector.feasible import feasible_guess

REL_TOL = 1e-6  # "best_rel": objective within this relative distance of the best known
MONOTONE = {"mu_strategy": "monotone", "mu_init": 1e-9}
MUMPS_NO_SCALING = {"mumps_permuting_scaling": 0, "mumps_scaling": 0}  # MUMPS' defaults: 7 and 77 (automatic)
# "today": the warm instance's options before docs/speed.md made the MUMPS options default (every path adds its
# options to these, so the recorded runs keep their meaning); "shipped" is `WARM_IPOPT` as it is now
# SPRAL without a GPU or NUMA placement, the whole elimination tree as one small (serial) subtree
SPRAL_SERIAL = {"spral_use_gpu": "no", "spral_ignore_numa": "yes", "spral_small_subtree_threshold": 1e9}
TODAY_WARM = {k: v for k, v in WARM_IPOPT.items() if k not in MUMPS_NO_SCALING}
FAST_STEP = {"fast_step_computation": "yes"}  # IPOPT trusts the linear solve: no residual, no refinement
# the Hessian regularisation's decay per iteration (IPOPT's default 1/3) and its first increase (100), on the LDLᵀ
HESSIAN_PERTURBATION = {
    "shipped+ldl+dec0.1": {"perturb_dec_fact": 0.1},
    "shipped+ldl+dec0.01": {"perturb_dec_fact": 0.01},
    "shipped+ldl+incfirst8": {"perturb_inc_fact_first": 8.0},
}


@dataclass(frozen=True)
class WarmPath:
    """One hypothesis: IPOPT options added to the warm instance's, a projection of the guess, JIT."""

    name: str
    ipopt: dict[str, Any] = field(default_factory=dict)
    project: bool = False
    jit: bool = False
    legacy_call: bool = False  # the IPOPT call as before docs/speed.md: numpy bounds converted on every call
    retry_shipped: bool = False  # a failed solve retries the shipped (MUMPS) warm instance before the cold one


PATHS: dict[str, WarmPath] = {
    p.name: p
    for p in (
        WarmPath("today"),
        WarmPath("shipped"),
        WarmPath("shipped+legacy_call", legacy_call=True),
        WarmPath("tuned", MONOTONE),
        WarmPath("project", {}, project=True),
        WarmPath("tuned+project", MONOTONE, project=True),
        WarmPath("tuned+noscale", {**MONOTONE, "nlp_scaling_method": "none"}),
        WarmPath("tuned+mumps", {**MONOTONE, **MUMPS_NO_SCALING}),
        WarmPath("tuned+brf0", {**MONOTONE, "bound_relax_factor": 0.0}),
        WarmPath("tuned+jit", MONOTONE, jit=True),
        WarmPath("mu1e-9", {"mu_init": 1e-9}),  # adaptive strategy: mu_init is inert (a control)
        WarmPath("today+mumps", MUMPS_NO_SCALING),
        WarmPath("today+noscale", {"nlp_scaling_method": "none"}),
        WarmPath("today+mumps+noscale", {**MUMPS_NO_SCALING, "nlp_scaling_method": "none"}),
        WarmPath("today+jit", {}, jit=True),
        WarmPath("shipped+loqo", {"mu_oracle": "loqo"}),
        WarmPath("shipped+probing", {"mu_oracle": "probing"}),
        WarmPath("shipped+never_monotone", {"adaptive_mu_globalization": "never-monotone-mode"}),
        WarmPath("shipped+no_soc", {"max_soc": 0}),
        WarmPath("shipped+mehrotra", {"mehrotra_algorithm": "yes"}),
        WarmPath("shipped+fast", FAST_STEP),  # no KKT residuals nor iterative refinement (docs/speed.md)
        WarmPath("today+mumps+jit", MUMPS_NO_SCALING, jit=True),
        WarmPath("monotone1e-6", {"mu_strategy": "monotone", "mu_init": 1e-6}),
        WarmPath("shipped+spral", {"linear_solver": "spral"}),  # SPRAL's SSIDS instead of MUMPS (docs/speed.md)
        WarmPath("shipped+spral1", {"linear_solver": "spral", **SPRAL_SERIAL}),  # with OMP_NUM_THREADS=1
    )
}


def register_ldl_shim() -> None:
    """The paths "shipped+ldl": the shipped options with the project's sparse LDLᵀ (`solvers.linear.ldl`) in place
    of MUMPS, this checkout's source built into a temporary folder that lives as long as the process, and
    "shipped+ldl+tuned": the same with the monotone μ strategy from μ₀ 1e-9 (`MONOTONE`), "shipped+ldl+jit": with
    the NLP's functions compiled (`jit`), "shipped+ldl+fast" (`FAST_STEP`) and the `HESSIAN_PERTURBATION` paths."""
    import tempfile

    from solvers.linear.ldl import build_ldl, ldl_options

    folder = Path(tempfile.mkdtemp(prefix="mol_env_ldl_"))
    options = ldl_options(build_ldl(folder))
    PATHS["shipped+ldl"] = WarmPath("shipped+ldl", options, retry_shipped=True)
    PATHS["shipped+ldl+tuned"] = WarmPath("shipped+ldl+tuned", {**options, **MONOTONE}, retry_shipped=True)
    PATHS["shipped+ldl+jit"] = WarmPath("shipped+ldl+jit", options, jit=True, retry_shipped=True)
    PATHS["shipped+ldl+fast"] = WarmPath("shipped+ldl+fast", {**options, **FAST_STEP}, retry_shipped=True)
    for name, regularisation in HESSIAN_PERTURBATION.items():  # IPOPT's inertia correction (docs/speed.md)
        PATHS[name] = WarmPath(name, {**options, **regularisation}, retry_shipped=True)


def build_solver(stage: IpoptStage[Any], path: WarmPath) -> tuple[ca.Function, float]:
    """(the warm IPOPT instance of `path` for `stage`, its build time [s])."""
    nlp = stage.nlp
    opts: dict[str, Any] = {
        **NLPSOL_OPTIONS,
        "ipopt": {**stage.options, **(WARM_IPOPT if path.name.startswith("shipped") else TODAY_WARM), **path.ipopt},
    }
    if path.jit:
        opts |= JIT_OPTIONS
    t0 = time.perf_counter()
    solver = ca.nlpsol("posture", "ipopt", {"x": nlp.w, "p": nlp.p, "f": nlp.f, "g": nlp.g}, opts)
    return solver, time.perf_counter() - t0


def legacy_call(
    nlp: Any, solver: ca.Function, x0: np.ndarray, p: np.ndarray, duals: dict[str, np.ndarray]
) -> dict[str, Any]:
    """`solvers.ipopt.call` as it was: every bound converted from numpy on each call, outputs via np.asarray."""
    r = solver(x0=x0, p=p, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg, **duals)
    stats = solver.stats()
    x = np.asarray(r["x"]).reshape(-1)
    g = np.asarray(r["g"]).reshape(-1)
    viol = np.maximum(np.maximum(nlp.lbg - g, g - nlp.ubg), 0.0)
    _ = {name: float(viol[sl].max()) for name, sl in nlp.constraints.blocks.items()}
    max_res = float(viol.max()) if viol.size else 0.0
    return {
        "x": x,
        "success": bool(stats.get("success", False)) and max_res <= 1e-5 and bool(np.all(np.isfinite(x))),
        "iterations": int(stats.get("iter_count", 0)),
        "ipopt_time_s": float(stats.get("t_wall_total", math.nan)),
        "objective": float(r["f"]),
        "lam_g": np.asarray(r["lam_g"]).reshape(-1),
        "lam_x": np.asarray(r["lam_x"]).reshape(-1),
    }


def run_path(
    problem: PostureProblem,
    solver: ca.Function,
    path: WarmPath,
    task: Any,
    x0: np.ndarray,
    p: np.ndarray,
    lam: Any,
    retry: ca.Function | None = None,
) -> dict[str, Any]:
    """One warm solve of the joint-limited stage by `path`, with today's cold fallback (after the shipped warm
    instance `retry` when `path.retry_shipped`, as `solvers.ipopt.run_stage` after a failed LDLᵀ solve); every
    attempt's iterations and times summed."""
    stage = problem.stages[-1]
    t0 = time.perf_counter()
    if path.project:
        x0 = feasible_guess(stage.nlp, problem.robot, task, x0)
    duals = {"lam_g0": lam["lam_g"], "lam_x0": lam["lam_x"]}
    r = (legacy_call if path.legacy_call else call)(stage.nlp, solver, x0, p, duals)
    out = {"iterations": r["iterations"], "ipopt_s": r["ipopt_time_s"], "fallback": False, "retried": False}
    if not r["success"] and path.retry_shipped and retry is not None:
        r2 = call(stage.nlp, retry, x0, p, duals)
        out = {**out, "iterations": r["iterations"] + r2["iterations"], "retried": True}
        out["ipopt_s"] = r["ipopt_time_s"] + r2["ipopt_time_s"]
        r = r2 | {"iterations": out["iterations"], "ipopt_time_s": out["ipopt_s"]}
    if not r["success"]:
        c = call(stage.nlp, stage.solver, x0, p, {})
        out |= {"iterations": r["iterations"] + c["iterations"], "ipopt_s": r["ipopt_time_s"] + c["ipopt_time_s"]}
        out["fallback"], r = True, c
    return out | {"wall_s": time.perf_counter() - t0, "success": r["success"], "objective": r["objective"]}


def _pct(values: Sequence[float], q: float) -> float | None:
    v = [x for x in values if x is not None and math.isfinite(x)]
    return float(np.percentile(v, q)) if v else None


def summarise(rows: list[dict[str, Any]], paths: Sequence[str]) -> dict[str, Any]:
    """Per path: the rates, medians and p90s of the module docstring over `rows` (one per task)."""
    out = {}
    for name in paths:
        recs = [r[name] for r in rows]
        best = [r["best"] for r in rows]
        ok = [x["success"] for x in recs]
        reach = [s and x["objective"] <= b + BEST_TOL for s, x, b in zip(ok, recs, best, strict=True)]
        rel = [s and x["objective"] <= b + REL_TOL * max(1.0, abs(b)) for s, x, b in zip(ok, recs, best, strict=True)]
        ref = "today" if "today" in paths else "shipped" if "shipped" in paths else None
        ratio = [x["wall_s"] / r[ref]["wall_s"] for x, r in zip(recs, rows, strict=True)] if ref else []
        wall = [x["wall_s"] * 1e3 for x in recs]
        out[name] = {
            "n": len(recs),
            "success_rate": float(np.mean(ok)),
            "best_rate": float(np.mean(reach)),
            "best_rel_rate": float(np.mean(rel)),
            "fallback_rate": float(np.mean([x["fallback"] for x in recs])),
            "retry_rate": float(np.mean([x.get("retried", False) for x in recs])),
            "median_wall_ms": _pct(wall, 50),
            "p90_wall_ms": _pct(wall, 90),
            "median_ipopt_ms": _pct([x["ipopt_s"] * 1e3 for x in recs], 50),
            "median_iterations": _pct([x["iterations"] for x in recs], 50),
            "p90_iterations": _pct([x["iterations"] for x in recs], 90),
            "median_ratio_vs_today": _pct(ratio, 50),
            "p90_ratio_vs_today": _pct(ratio, 90),
        }
        if ref:
            today = _pct([r[ref]["wall_s"] * 1e3 for r in rows], 50)
            out[name]["ratio_of_medians_vs_today"] = (out[name]["median_wall_ms"] or math.nan) / (today or math.nan)
    return out


def _best(row: dict[str, Any], paths: Sequence[str], more: Sequence[float]) -> float:
    objs = [row[n]["objective"] for n in paths if row[n]["success"]] + list(more)
    return min(objs) if objs else math.inf


def bench(
    families: Sequence[str],
    ranges: Sequence[str],
    n_tasks: int,
    paths: Sequence[str],
    refs: int,
    seed: int,
    neighbour_m: float = 0.0,
) -> dict[str, Any]:
    """The A/B runs of the module docstring; returns {"builds_s", "ranges": {r: {"all", family...}}} and with
    `neighbour_m` > 0 "neighbours" of the same shape: every path re-solving the task with one target moved by
    `neighbour_m` [m] (`eval.bench.solve.moved_task`) from today's solution of the task with its multipliers
    (best known: the best over the paths)."""
    from eval.bench.solve import moved_task
    from training.pretrained import learned_provider

    robot = coman()
    provider = learned_provider(robot)
    # MUMPS on the warm instances of the problems' own solves (the references, the neighbours' base solutions)
    problems = {f: PostureProblem(robot, TaskSampler(f).nominal, "III", warm_linear_solver="mumps") for f in families}
    solvers, builds = {}, {}
    for f in families:
        for name in paths:
            solvers[f, name], builds[f"{f}/{name}"] = build_solver(problems[f].stages[-1], PATHS[name])
        if any(PATHS[name].retry_shipped for name in paths):
            solvers[f, "retry"] = (
                solvers.get((f, "shipped")) or build_solver(problems[f].stages[-1], PATHS["shipped"])[0]
            )
    out: dict[str, Any] = {}
    near: dict[str, Any] = {}
    records: list[dict[str, Any]] = []  # per task and path: what decides the rates, to look at task by task
    for r in ranges:
        rows: dict[str, list[dict[str, Any]]] = {f: [] for f in families}
        moved: dict[str, list[dict[str, Any]]] = {f: [] for f in families}
        for j, (f, i, task) in enumerate(evaluation_tasks(n_tasks * len(families), seed, r, families)):
            pb = problems[f]
            p = pb.parameters(task, checked=True)
            guess = provider.guesses(pb, task)[0]
            order = np.random.default_rng([seed, j]).permutation(len(paths))
            row: dict[str, Any] = {"task": i}
            for k in order:
                row[paths[k]] = run_path(
                    pb,
                    solvers[f, paths[k]],
                    PATHS[paths[k]],
                    task,
                    guess.x,
                    p,
                    guess.multipliers,
                    solvers.get((f, "retry")),
                )
            ref = [pb.solve(task=task, init="random", seed=SEED_STRIDE * j + k) for k in range(1, refs + 1)]
            row["best"] = _best(row, paths, [s.objective for s in ref if s.success])
            rows[f].append(row)
            records += _records(row, paths, r, f, "learned")
            if neighbour_m > 0:
                sol = pb.solve(task=task, init=guess)
                if not (sol.success and sol.lam_g is not None and sol.lam_x is not None):
                    continue
                other = moved_task(task, neighbour_m, np.random.default_rng([seed, j, 1]))
                q = pb.parameters(other, checked=True)
                lam = {"lam_g": sol.lam_g, "lam_x": sol.lam_x}
                nrow: dict[str, Any] = {"task": i}
                for k in order:
                    nrow[paths[k]] = run_path(
                        pb, solvers[f, paths[k]], PATHS[paths[k]], other, sol.x, q, lam, solvers.get((f, "retry"))
                    )
                nrow["best"] = _best(nrow, paths, [])
                moved[f].append(nrow)
                records += _records(nrow, paths, r, f, "neighbour")
        out[r] = {"all": summarise([x for f in families for x in rows[f]], paths)}
        out[r] |= {f: summarise(v, paths) for f, v in rows.items()}
        if neighbour_m > 0:
            near[r] = {"all": summarise([x for f in families for x in moved[f]], paths)}
            near[r] |= {f: summarise(v, paths) for f, v in moved.items() if v}
    result = {"builds_s": builds, "ranges": out} | ({"neighbours": near} if neighbour_m > 0 else {})
    return result | {"records": records}


def _records(row: dict[str, Any], paths: Sequence[str], ranges: str, family: str, kind: str) -> list[dict[str, Any]]:
    """One JSON record per path of a task's `row`: objective, success, iterations, fallback, retry, wall [s]."""
    keys = ("objective", "success", "iterations", "fallback", "retried", "wall_s")
    base = {"ranges": ranges, "family": family, "kind": kind, "task": row["task"], "best": row["best"]}
    return [base | {"path": name} | {k: row[name].get(k) for k in keys} for name in paths]


def floor(families: Sequence[str], n_tasks: int, paths: Sequence[str], repeats: int, seed: int) -> dict[str, Any]:
    """Each path's warm instance started at today's optimum with its multipliers: wall, IPOPT time, iterations."""
    from training.pretrained import learned_provider

    robot = coman()
    provider = learned_provider(robot)
    out: dict[str, Any] = {}
    for f in families:
        pb = PostureProblem(robot, TaskSampler(f).nominal, "III")
        stage = pb.stages[-1]
        built = {name: build_solver(stage, PATHS[name])[0] for name in paths}
        rec: dict[str, list[tuple[float, float, int]]] = {name: [] for name in paths}
        for _, _, task in evaluation_tasks(n_tasks, seed, "default", [f]):
            sol = pb.solve(task=task, init=provider.guesses(pb, task)[0])
            if not sol.success or sol.lam_g is None or sol.lam_x is None:
                continue
            p = pb.parameters(task, checked=True)
            duals = {"lam_g0": sol.lam_g, "lam_x0": sol.lam_x}
            for rep in range(repeats):
                for k in np.random.default_rng([seed, rep]).permutation(len(paths)):
                    t0 = time.perf_counter()
                    fn = legacy_call if PATHS[paths[k]].legacy_call else call
                    r = fn(stage.nlp, built[paths[k]], sol.x, p, duals)
                    rec[paths[k]].append((time.perf_counter() - t0, r["ipopt_time_s"], r["iterations"]))
        out[f] = {
            name: {
                "n": len(v),
                "median_wall_ms": _pct([a * 1e3 for a, _, _ in v], 50),
                "p90_wall_ms": _pct([a * 1e3 for a, _, _ in v], 90),
                "median_ipopt_ms": _pct([b * 1e3 for _, b, _ in v], 50),
                "median_iterations": _pct([c for _, _, c in v], 50),
            }
            for name, v in rec.items()
        }
    return out


def _print(summary: dict[str, Any], key: str = "ranges") -> None:
    head = f"{'path':16s} {'succ':>6s} {'best':>6s} {'med ms':>7s} {'p90 ms':>7s} {'ipopt':>6s} {'it':>5s}"
    head += f" {'p90it':>5s}"
    for r, by in summary[key].items():
        for f, table in by.items():
            print(f"\n== {key} {r} / {f}\n{head} {'ratio':>6s} {'p90r':>6s} {'fb':>5s} {'retry':>5s}")
            for name, s in table.items():
                ratio, p90r = s["median_ratio_vs_today"], s["p90_ratio_vs_today"]
                print(
                    f"{name:16s} {100 * s['success_rate']:5.1f}% {100 * s['best_rate']:5.1f}% "
                    f"{s['median_wall_ms']:7.2f} "
                    f"{s['p90_wall_ms']:7.2f} {s['median_ipopt_ms']:6.2f} {s['median_iterations']:5.1f} "
                    f"{s['p90_iterations']:5.1f} {ratio if ratio is not None else math.nan:6.3f} "
                    f"{p90r if p90r is not None else math.nan:6.3f} {100 * s['fallback_rate']:4.1f}% "
                    f"{100 * s.get('retry_rate', 0.0):4.1f}%"
                )


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tasks", type=int, default=100, help="tasks per family and range setting")
    ap.add_argument("--ranges", nargs="+", default=["default", "held_out"])
    ap.add_argument("--families", nargs="+", default=family_names())
    ap.add_argument("--paths", default="today,tuned,project,tuned+project", help=f"comma list of {list(PATHS)}")
    ap.add_argument("--refs", type=int, default=3, help="random starts per task for the best-known objective")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--neighbours", type=float, default=0.0, help="also re-solve neighbours moved by this [m]")
    ap.add_argument("--floor", action="store_true", help="time the 0-iteration call at the optimum instead")
    ap.add_argument("--floor-repeats", type=int, default=5)
    ap.add_argument("--json", default=None, help="write the results here")
    ap.add_argument("--ldl-shim", action="store_true", help="add the path shipped+ldl (solvers/linear/ldl.py)")
    a = ap.parse_args(argv)
    if a.ldl_shim:
        register_ldl_shim()
    paths = a.paths.split(",")
    unknown = [p for p in paths if p not in PATHS]
    if unknown:
        raise SystemExit(f"error: unknown paths {unknown}; choose from {list(PATHS)}")
    if any(PATHS[p].jit for p in paths) and shutil.which("gcc") is None and shutil.which("cc") is None:
        raise SystemExit("error: a JIT path needs a C compiler (gcc or cc) on PATH")
    settings = {k: v for k, v in vars(a).items() if k != "json"} | {"paths": paths}
    t0 = time.perf_counter()
    if a.floor:
        result: dict[str, Any] = {"floor": floor(a.families, a.tasks, paths, a.floor_repeats, a.seed)}
        for f, table in result["floor"].items():
            print(f"\n== floor / {f}")
            for name, s in table.items():
                print(
                    f"{name:16s} wall {s['median_wall_ms']:6.3f} ms (p90 {s['p90_wall_ms']:6.3f}) ipopt "
                    f"{s['median_ipopt_ms']:6.3f} ms, {s['median_iterations']} it, n={s['n']}"
                )
    else:
        result = bench(a.families, a.ranges, a.tasks, paths, a.refs, a.seed, a.neighbours)
        _print(result)
        if a.neighbours > 0:
            _print(result, "neighbours")
    result = {"settings": settings, "wall_time_s": time.perf_counter() - t0} | result
    if a.json:
        write_text_atomic(a.json, json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
