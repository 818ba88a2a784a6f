"""Before/after benchmark in ONE process: another checkout's `solvers` (before) against this one's (after).

    git worktree add /tmp/before 193f385 --detach
    python -m eval.bench.before_after --before /tmp/before --trials 200 --json out/before_after.json

Trial k solves random start k (seed k) with both packages, alternating which goes first, so that the load of a
shared machine hits both alike. Times: `solve_time_s` (wall time around the solver calls, the `bench solve`
column) and IPOPT's own wall time (`t_wall_total`, summed over stages), median and p90 [ms]. "same opt" counts
the starts that reach the best objective found by either package (within 1e-5). `--warm` also times re-solves
of neighbours (one target moved 2 cm / 5 cm) from each package's own optimum: before from the primal point (its
only warm start), after with multipliers.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
POSTURE = ("b", "e1", "e2", "e3")
NO_TORQUES = False  # --no-torques: Q_tau = 0, Q_F = 1 (the paper's "w/o torques")


def load_before(path: Path) -> Any:
    """Import `solvers` from `path`, then drop it from sys.modules so that this checkout's can be imported."""
    if "solvers" in sys.modules:
        raise RuntimeError("load the before package before any `solvers` import")
    sys.path.insert(0, str(path))
    mod = importlib.import_module("solvers")
    importlib.import_module("solvers.problem")
    sys.path.remove(str(path))
    for name in [m for m in sys.modules if m == "solvers" or m.startswith("solvers.")]:
        del sys.modules[name]
    if not str(Path(mod.__file__).resolve()).startswith(str(path.resolve())):
        raise RuntimeError(f"before package came from {mod.__file__}")
    return mod


def instrument_before(before: Any) -> None:
    """Record IPOPT's own time in the before package (its solvers lack `record_time`)."""
    cls = before.problem.PostureProblem
    original = cls._run

    def _run(self: Any, stage: Any, x0: Any, p: Any) -> dict[str, Any]:
        r = original(self, stage, x0, p)
        self.ipopt_times.append(float(stage.solver.stats().get("t_wall_total", np.nan)))
        return r

    cls._run = _run


def record_time_everywhere() -> None:
    nlpsol = ca.nlpsol

    def patched(name: str, plugin: str, problem: Any, opts: dict[str, Any]) -> Any:
        return nlpsol(name, plugin, problem, {**opts, "record_time": True})

    ca.nlpsol = patched


def posture_index(nlp: Any) -> np.ndarray:
    return np.concatenate(
        [
            np.arange(sl.start, sl.stop)
            for n, sl in nlp.variables.blocks.items()
            if n in POSTURE or n.endswith((".x1", ".x2"))
        ]
    )


class Side:
    """One package's problem for a task and variant, with its per-start records."""

    def __init__(self, pkg: Any, task_dict: dict[str, Any], variant: str, after: bool) -> None:
        self.pkg, self.after = pkg, after
        self.task = pkg.Task.from_dict(task_dict)
        weights = pkg.ObjectiveWeights(torque=0.0, force=1.0) if NO_TORQUES else None
        self.problem = pkg.PostureProblem(pkg.coman(), self.task, variant, weights=weights)
        self.problem.ipopt_times = []
        self.idx = posture_index(self.problem.nlp)
        self.rec: dict[str, list[Any]] = {"it": [], "ms": [], "ipopt_ms": [], "ok": [], "obj": [], "post": []}

    def solve(self, **kw: Any) -> Any:
        self.problem.ipopt_times = []
        sol = self.problem.solve(**kw)
        ipopt = sum(s["ipopt_time_s"] for s in sol.stages) if self.after else sum(self.problem.ipopt_times)
        sol.ipopt_ms = ipopt * 1e3
        return sol

    def add(self, sol: Any) -> None:
        for key, val in (
            ("it", sol.iterations),
            ("ms", sol.solve_time_s * 1e3),
            ("ipopt_ms", sol.ipopt_ms),
            ("ok", sol.success),
            ("obj", sol.objective),
        ):
            self.rec[key].append(val)
        if sol.success:
            self.rec["post"].append(sol.x[self.idx])


def summary(rec: dict[str, list[Any]], best: float) -> dict[str, Any]:
    ok, obj = np.array(rec["ok"]), np.array(rec["obj"])
    post = np.stack(rec["post"]) if len(rec["post"]) > 1 else None
    return {
        "n": len(ok),
        "median_iterations": float(np.median(rec["it"])),
        "median_ms": float(np.median(rec["ms"])),
        "p90_ms": float(np.percentile(rec["ms"], 90)),
        "ipopt_median_ms": float(np.median(rec["ipopt_ms"])),
        "ipopt_p90_ms": float(np.percentile(rec["ipopt_ms"], 90)),
        "success_rate": float(ok.mean()),
        "same_opt": float(np.mean(ok & (np.abs(obj - best) <= 1e-5))),
        "best_objective": float(obj[ok].min()) if ok.any() else float("nan"),
        "max_std": float(np.std(post, axis=0).max()) if post is not None else float("nan"),
    }


def compare(before: Any, after: Any, task: str, variant: str, trials: int) -> dict[str, Any]:
    d = after.canonical_task(task).to_dict()
    sides = {"before": Side(before, d, variant, False), "after": Side(after, d, variant, True)}
    for k in range(trials):
        for name in ("before", "after") if k % 2 == 0 else ("after", "before"):
            sides[name].add(sides[name].solve(init="random", seed=k))
    objs = [o for s in sides.values() for o, ok in zip(s.rec["obj"], s.rec["ok"], strict=True) if ok]
    best = min(objs) if objs else float("nan")
    out = {name: summary(s.rec, best) for name, s in sides.items()}
    out["ratio_median_ms"] = out["after"]["median_ms"] / out["before"]["median_ms"]
    out["ratio_ipopt_median_ms"] = out["after"]["ipopt_median_ms"] / out["before"]["ipopt_median_ms"]
    return {"task": task, "variant": variant, **out}


def compare_warm(before: Any, after: Any, task: str, variant: str, trials: int, distance: float) -> dict[str, Any]:
    from eval.bench.solve import moved_task

    d = after.canonical_task(task).to_dict()
    b, a = Side(before, d, variant, False), Side(after, d, variant, True)
    rng = np.random.default_rng(0)
    rows: dict[str, list[Any]] = {"before": [], "after": []}
    for k in range(trials):
        refs = {"before": b.solve(seed=k), "after": a.solve(seed=k)}
        if not (refs["before"].success and refs["after"].success):
            continue
        target = moved_task(a.task, distance, rng).to_dict()
        for name in ("before", "after") if k % 2 == 0 else ("after", "before"):
            side = b if name == "before" else a
            sol = side.solve(task=side.pkg.Task.from_dict(target), init=refs[name])
            rows[name].append((sol.iterations, sol.solve_time_s * 1e3, sol.ipopt_ms, sol.success))
    out: dict[str, Any] = {"task": task, "variant": variant, "distance_m": distance}
    for name, r in rows.items():
        arr = np.array(r, dtype=float)
        out[name] = {
            "n": len(r),
            "median_iterations": float(np.median(arr[:, 0])),
            "median_ms": float(np.median(arr[:, 1])),
            "p90_ms": float(np.percentile(arr[:, 1], 90)),
            "ipopt_median_ms": float(np.median(arr[:, 2])),
            "success_rate": float(arr[:, 3].mean()),
        }
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--before", type=Path, required=True, help="checkout of the base commit")
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--variant", action="append", help="II and/or III (default both)")
    ap.add_argument("--task", action="append", help="tasks (default all six)")
    ap.add_argument("--warm", action="store_true", help="also neighbours at 2 cm and 5 cm")
    ap.add_argument("--no-torques", action="store_true", help="Q_tau = 0, Q_F = 1 (paper's w/o torques)")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    global NO_TORQUES
    NO_TORQUES = args.no_torques
    record_time_everywhere()
    before = load_before(args.before)
    instrument_before(before)
    sys.path.insert(0, str(ROOT))
    after = importlib.import_module("solvers")
    importlib.import_module("solvers.problem")
    print(f"before: {before.__file__}\nafter:  {after.__file__}", flush=True)
    names = args.task or after.canonical_task_names()
    rows, warm = [], []
    for variant in args.variant or ["II", "III"]:
        for task in names:
            r = compare(before, after, task, variant, args.trials)
            rows.append(r)
            bf, af = r["before"], r["after"]
            print(
                f"{task:15s} {variant:>3s} N={bf['n']} | it {bf['median_iterations']:5.1f} -> "
                f"{af['median_iterations']:5.1f} | ms {bf['median_ms']:5.1f}/{bf['p90_ms']:5.1f} -> "
                f"{af['median_ms']:5.1f}/{af['p90_ms']:5.1f} x{r['ratio_median_ms']:.2f} | ipopt "
                f"{bf['ipopt_median_ms']:5.1f} -> {af['ipopt_median_ms']:5.1f} x{r['ratio_ipopt_median_ms']:.2f} | "
                f"succ {bf['success_rate']:.3f} -> {af['success_rate']:.3f} | same {bf['same_opt']:.3f} -> "
                f"{af['same_opt']:.3f} | std {bf['max_std']:.1e} -> {af['max_std']:.1e}",
                flush=True,
            )
            if args.warm:
                for dist in (0.02, 0.05):
                    w = compare_warm(before, after, task, variant, min(args.trials, 50), dist)
                    warm.append(w)
                    print(
                        f"   warm +{dist * 100:.0f} cm N={w['after']['n']}: it {w['before']['median_iterations']:.1f}"
                        f" -> {w['after']['median_iterations']:.1f}, ms {w['before']['median_ms']:.1f} -> "
                        f"{w['after']['median_ms']:.1f}, succ {w['before']['success_rate']:.2f} -> "
                        f"{w['after']['success_rate']:.2f}",
                        flush=True,
                    )
    if args.json:
        import platform

        import casadi

        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(
            json.dumps(
                {
                    "trials": args.trials,
                    "before": str(args.before),
                    "rows": rows,
                    "warm": warm,
                    "casadi": casadi.__version__,
                    "python": platform.python_version(),
                },
                indent=2,
            )
        )


if __name__ == "__main__":
    main()
