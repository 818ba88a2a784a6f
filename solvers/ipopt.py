"""The IPOPT runner shared by every posture formulation: solver construction, cold and warm solves, results.

It knows an NLP only by its layout (`NLPLayout`): the CasADi symbols and expressions w, p, f, g, the bounds
lbx, ubx, lbg, ubg, and the named blocks of the variables and constraints. Units are the NLP's own
(normalised for the posture models); times are seconds.

* `build_stage(nlp, options, jit=False)`: one IPOPT instance for an NLP (`expand`, IPOPT's own timing recorded;
  `jit`: the NLP's functions compiled to C, when a compiler is found, else the interpreted instance);
* `run_stage(stage, x0, p, lam, start)`: a cold solve, or when `lam` holds IPOPT's multipliers a warm solve on a
  second instance with `WARM_IPOPT` (built on first use), falling back on the cold one if it fails;
* `call(nlp, solver, x0, p, duals)`: one IPOPT call and its result (the bounds are converted to CasADi once per
  NLP, not per call);
* `nlp_layout(nlp)`: the named blocks that decide whether a solution's multipliers fit an NLP.
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import time
import weakref
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Generic, Protocol, TypeVar

import casadi as ca
import numpy as np

from solvers.errors import MolEnvError
from solvers.nlp.layout import BlockLayout

RESIDUAL_TOL = 1e-5  # largest constraint violation [normalised units] for `success`
DEFAULT_IPOPT: dict[str, Any] = {
    "max_iter": 250,  # as the paper's SNOPT set-up
    "tol": 1e-6,
    "constr_viol_tol": 1e-6,
    "acceptable_tol": 1e-5,
    "acceptable_iter": 5,
    "mu_strategy": "adaptive",
    "min_refinement_steps": 0,  # measured: same iterations and optima, IPOPT time 0.93x (README, "Benchmark")
    "print_level": 0,
    "sb": "yes",
}
# Added to the options of the warm-start instance, used when an init carries IPOPT's multipliers: start at the
# given primal-dual point and do not push it away from its active bounds (IPOPT's defaults would move it by up
# to 1e-2 relative). mu_init only acts with the monotone strategy (IPOPT's documentation), so under the adaptive
# strategy it is inert; the monotone strategy on the warm instance took 1-12 more iterations per neighbour, and
# with mu_init 1e-9 it saves 2 of 8 median iterations from a learned guess but reaches the best optimum less
# often on held_out tasks (94.8 % against 95.5 %; docs/speed.md). MUMPS without its automatic (permuting)
# scaling: the same iterations, successes and optima on 1200 learned and 1200 neighbour warm starts, 0.92-0.95x
# the wall time of the solve (docs/speed.md, `python -m eval.bench.warm_paths`).
WARM_IPOPT: dict[str, Any] = {
    "warm_start_init_point": "yes",
    "mu_init": 1e-6,
    "warm_start_bound_push": 1e-9,
    "warm_start_bound_frac": 1e-9,
    "warm_start_slack_bound_push": 1e-9,
    "warm_start_slack_bound_frac": 1e-9,
    "warm_start_mult_bound_push": 1e-9,
    "mumps_permuting_scaling": 0,
    "mumps_scaling": 0,
}
# `jit=True`: CasADi's C code of the NLP functions, compiled with the system's compiler (2-3.5 s per instance;
# 0.96x the wall time of a warm solve, 0.89-0.91x with the MUMPS options above).
JIT_OPTIONS: dict[str, Any] = {"jit": True, "compiler": "shell", "jit_options": {"flags": ["-O1"], "verbose": False}}
MERIT_PENALTY = 10.0  # weight of the violations in `merit` (as Posture-v0's default penalty)
TIMING_KEYS = ("status", "iterations", "solve_time_s", "ipopt_time_s")  # what a failed warm attempt keeps
SUMMARY_KEYS = (*TIMING_KEYS, "success", "max_residual", "objective", "start")  # a stage's entry in `stages`


class NLPLayout(Protocol):
    """What the runner needs of an NLP: symbols, expressions, bounds and named blocks."""

    w: ca.SX
    p: ca.SX
    f: ca.SX
    g: ca.SX
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    variables: BlockLayout
    constraints: BlockLayout

    @property
    def n_variables(self) -> int: ...

    @property
    def n_constraints(self) -> int: ...


N = TypeVar("N", bound=NLPLayout)


@dataclass
class IpoptStage(Generic[N]):
    """One NLP with its IPOPT instance; `options` is the caller's option dict (read again for the warm one);
    `jit`: whether the instances are asked to compile the NLP functions (`JIT_OPTIONS`)."""

    nlp: N
    options: dict[str, Any]
    solver: ca.Function
    warm_solver: ca.Function | None = None  # built on the first warm start, then kept
    fg: ca.Function | None = None  # (w, p) -> (f, g), built on the first `merit` call, then kept
    jit: bool = False


def c_compiler() -> str | None:
    """The C compiler CasADi's JIT would call (`$CC`, else gcc, else cc), or None when there is none."""
    for name in (os.environ.get("CC"), "gcc", "cc"):
        if name and shutil.which(name):
            return name
    return None


def nlpsol(nlp: NLPLayout, ipopt: dict[str, Any], *, jit: bool = False) -> ca.Function:
    """An IPOPT instance for `nlp` (SX expanded, IPOPT's timing recorded, a failure is a status). With `jit`, its
    functions are compiled to C (`JIT_OPTIONS`) when a compiler is found and compiles them; otherwise, without a
    word, the interpreted instance: JIT changes the time, never the result."""
    problem = {"x": nlp.w, "p": nlp.p, "f": nlp.f, "g": nlp.g}
    opts = {"expand": True, "print_time": False, "record_time": True, "error_on_fail": False, "ipopt": ipopt}
    if jit and c_compiler() is not None:
        try:
            return ca.nlpsol("posture", "ipopt", problem, {**opts, **JIT_OPTIONS})
        except RuntimeError:  # the compiler failed: fall back on the interpreted instance
            pass
    return ca.nlpsol("posture", "ipopt", problem, opts)


def build_stage(nlp: N, options: dict[str, Any], *, jit: bool = False) -> IpoptStage[N]:
    """The stage of `nlp` with its cold instance built now (IPOPT `options`, e.g. `DEFAULT_IPOPT`; `jit`: see
    `nlpsol`)."""
    return IpoptStage(nlp, options, nlpsol(nlp, options, jit=jit), jit=jit)


def warm_solver(stage: IpoptStage[Any]) -> ca.Function:
    """The stage's second IPOPT instance, with `WARM_IPOPT` (built once, on first use; not an NLP build)."""
    if stage.warm_solver is None:
        stage.warm_solver = nlpsol(stage.nlp, {**stage.options, **WARM_IPOPT}, jit=stage.jit)
    return stage.warm_solver


def merit_function(stage: IpoptStage[Any]) -> ca.Function:
    """The stage's function (w, p) -> (f, g) of `violations` and `merit` (built once, on first use)."""
    if stage.fg is None:
        stage.fg = ca.Function("merit", [stage.nlp.w, stage.nlp.p], [stage.nlp.f, stage.nlp.g])
    return stage.fg


def violations(stage: IpoptStage[Any], x: np.ndarray, p: np.ndarray) -> tuple[float, np.ndarray]:
    """(f(x), the constraint violations then the bound violations, each ≥ 0) at a point `x` of the stage
    (normalised units), without a solve; the function of f and g is built on first use, then kept."""
    nlp = stage.nlp
    f, g = merit_function(stage)(x, p)
    g = np.asarray(g).reshape(-1)
    viol = np.concatenate(
        [np.maximum(np.maximum(nlp.lbg - g, g - nlp.ubg), 0.0), np.maximum(np.maximum(nlp.lbx - x, x - nlp.ubx), 0.0)]
    )
    return float(f), viol


def merit(stage: IpoptStage[Any], x: np.ndarray, p: np.ndarray, penalty: float = MERIT_PENALTY) -> float:
    """The merit f(x) + penalty · (Σ constraint violations + Σ bound violations) of a point `x` of the stage
    (normalised units): a cheap score (about 20 µs, no solve) to choose between candidate starts."""
    f, viol = violations(stage, x, p)
    return f + penalty * float(viol.sum())


def run_stage(
    stage: IpoptStage[Any], x0: np.ndarray, p: np.ndarray, lam: dict[str, np.ndarray] | None, start: str
) -> dict[str, Any]:
    """One stage: the warm instance when `lam` is given, falling back on the cold one if it fails.

    Returns the result of `call` with "start" ("warm", "warm_fallback" or the given `start`), and after a
    fallback "warm_attempt" (the failed warm solve's `TIMING_KEYS`) with iterations and times summed.
    """
    if lam is None:
        return call(stage.nlp, stage.solver, x0, p, {}) | {"start": start}
    warm = call(stage.nlp, warm_solver(stage), x0, p, {"lam_g0": lam["lam_g"], "lam_x0": lam["lam_x"]})
    if warm["success"]:
        return warm | {"start": "warm"}
    cold = call(stage.nlp, stage.solver, x0, p, {})
    attempt = {key: warm[key] for key in TIMING_KEYS}
    return cold | {
        "start": "warm_fallback",
        "warm_attempt": attempt,
        "iterations": cold["iterations"] + warm["iterations"],
        "solve_time_s": cold["solve_time_s"] + warm["solve_time_s"],
        "ipopt_time_s": cold["ipopt_time_s"] + warm["ipopt_time_s"],
    }


_BOUNDS: dict[int, tuple[weakref.ref[Any], tuple[np.ndarray, ...], list[ca.DM]]] = {}


def _dm_bounds(nlp: NLPLayout) -> list[ca.DM]:
    """lbx, ubx, lbg, ubg of `nlp` as CasADi matrices, converted once (about 30 µs each) and kept while `nlp` lives
    and its bound arrays hold the same numbers."""
    arrays = (nlp.lbx, nlp.ubx, nlp.lbg, nlp.ubg)
    key = id(nlp)
    hit = _BOUNDS.get(key)
    if hit is not None and hit[0]() is nlp and all(np.array_equal(a, b) for a, b in zip(hit[1], arrays, strict=True)):
        return hit[2]
    dms = [ca.DM(np.asarray(a, dtype=float)) for a in arrays]
    _BOUNDS[key] = (weakref.ref(nlp, lambda _, k=key: _BOUNDS.pop(k, None)), tuple(np.array(a) for a in arrays), dms)
    return dms


def _flat(value: ca.DM) -> np.ndarray:
    """A CasADi column as a flat array (twice as fast as `np.asarray`)."""
    return np.array(value.nonzeros(), dtype=float) if value.is_dense() else np.asarray(value, dtype=float).ravel()


def call(
    nlp: NLPLayout, solver: ca.Function, x0: np.ndarray, p: np.ndarray, duals: dict[str, np.ndarray]
) -> dict[str, Any]:
    """One IPOPT call: x, status, success (IPOPT's and max residual ≤ `RESIDUAL_TOL` and x finite),
    iterations, solve_time_s (wall, this process), ipopt_time_s (IPOPT's own), objective, max_residual,
    residuals per constraint block, and the multipliers lam_g, lam_x."""
    t0 = time.perf_counter()
    lbx, ubx, lbg, ubg = _dm_bounds(nlp)
    r = solver(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, **duals)
    dt = time.perf_counter() - t0
    stats = solver.stats()
    x = _flat(r["x"])
    g = _flat(r["g"])
    viol = np.maximum(np.maximum(nlp.lbg - g, g - nlp.ubg), 0.0)
    residuals = {name: float(viol[sl].max()) for name, sl in nlp.constraints.blocks.items()}
    max_res = float(viol.max()) if viol.size else 0.0
    ok = bool(stats.get("success", False)) and max_res <= RESIDUAL_TOL and bool(np.all(np.isfinite(x)))
    return {
        "x": x,
        "status": str(stats.get("return_status", "unknown")),
        "success": ok,
        "iterations": int(stats.get("iter_count", 0)),
        "solve_time_s": dt,
        "ipopt_time_s": float(stats.get("t_wall_total", math.nan)),
        "objective": float(r["f"]),
        "max_residual": max_res,
        "residuals": residuals,
        "lam_g": _flat(r["lam_g"]),
        "lam_x": _flat(r["lam_x"]),
    }


def stage_summary(result: dict[str, Any], joint_limits: bool) -> dict[str, Any]:
    """A stage's entry in `Solution.stages`: `SUMMARY_KEYS` of `run_stage`'s result, "joint_limits", and the
    failed warm attempt after a fallback."""
    return (
        {key: result[key] for key in SUMMARY_KEYS}
        | {"joint_limits": joint_limits}
        | ({"warm_attempt": result["warm_attempt"]} if "warm_attempt" in result else {})
    )


def nlp_layout(nlp: NLPLayout) -> dict[str, dict[str, list[int]]]:
    """The named variable and constraint blocks of `nlp`: a solution's multipliers fit a stage iff these match.
    Computed once per NLP (its blocks do not change after the build); callers must not modify the result."""
    cached = getattr(nlp, "_layout_dict", None)
    if cached is None:
        cached = {"variables": nlp.variables.to_dict(), "constraints": nlp.constraints.to_dict()}
        with contextlib.suppress(AttributeError):  # an NLP that takes no new attribute: computed every time
            nlp._layout_dict = cached  # type: ignore[attr-defined]
    return cached


def checked_multipliers(nlp: NLPLayout, multipliers: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """`multipliers` ({"lam_g": ..., "lam_x": ...}) as flat arrays of `nlp`'s sizes, or a `MolEnvError`."""
    out = {}
    for key, n in (("lam_g", nlp.n_constraints), ("lam_x", nlp.n_variables)):
        if not isinstance(multipliers, Mapping) or key not in multipliers:
            raise MolEnvError("init_multipliers must be a mapping with 'lam_g' and 'lam_x'")
        try:
            a = np.asarray(multipliers[key], dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise MolEnvError(f"init_multipliers[{key!r}] must be numbers") from None
        if a.size != n or not np.all(np.isfinite(a)):
            raise MolEnvError(f"init_multipliers[{key!r}] must hold {n} finite numbers, got {a.size}")
        out[key] = a
    return out
