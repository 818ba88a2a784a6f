"""The IPOPT runner shared by every posture formulation: solver construction, cold and warm solves, results.

It knows an NLP only by its layout (`NLPLayout`): the CasADi symbols and expressions w, p, f, g, the bounds
lbx, ubx, lbg, ubg, and the named blocks of the variables and constraints. Units are the NLP's own
(normalised for the posture models); times are seconds.

* `build_stage(nlp, options, jit=False)`: one IPOPT instance for an NLP (`expand`, IPOPT's own timing recorded;
  `jit`: the NLP's functions compiled to C, when a compiler is found, else the interpreted instance);
* `run_stage(stage, x0, p, lam, start)`: a cold solve, or when `lam` holds IPOPT's multipliers a warm solve on a
  second instance with `WARM_IPOPT` (built on first use), falling back on the cold one if it fails;
* `call(nlp, solver, x0, p, duals)`: one IPOPT call and its result, through the solver's low-overhead buffer
  (numpy arrays bound once; no conversion of arguments or outputs to CasADi matrices);
* `nlp_layout(nlp)`: the named blocks that decide whether a solution's multipliers fit an NLP.
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Generic, Protocol, TypeVar

import casadi as ca
import numpy as np

from solvers.compiler import c_compiler
from solvers.errors import MolEnvError
from solvers.linear.ldl import check_linear_solver, warm_linear_options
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
# Added to the warm instance when MUMPS factors its KKT systems (a `Solution`'s warm starts, the retry of a failed
# LDLᵀ solve): IPOPT takes the linear solve as it comes, without the residual of the full system and iterative
# refinement. Measured on 1 200 learned warm starts and 1 200 neighbours per range setting: the same success and
# best optimum on every task, objectives within 3e-9, the iterations different on 1-3.5 % of the tasks (either
# way), 0.96-0.97x the time of the solve. Not on the LDLᵀ's instance, whose static pivots the refinement corrects:
# there 0.80x, but the best optimum reached on 95.3 % against 95.6 % of 3 000 held-out learned starts (docs/speed.md).
MUMPS_WARM_IPOPT: dict[str, Any] = {"fast_step_computation": "yes"}
# `jit=True`: CasADi's C code of the NLP functions, compiled with the system's compiler (2-3.5 s per instance;
# 0.96x the wall time of a warm solve, 0.89-0.91x with the MUMPS options above).
JIT_OPTIONS: dict[str, Any] = {"jit": True, "compiler": "shell", "jit_options": {"flags": ["-O1"], "verbose": False}}
# CasADi's own options of every instance: SX expanded, IPOPT's timing recorded, a failure a status; no `lam_p` (the
# parameters' multipliers, which nothing here reads: CasADi would evaluate the Lagrangian's gradient once more after
# each solve; the same iterates and results bit for bit, 0.95-0.97x the time of a learned warm solve, docs/speed.md)
NLPSOL_OPTIONS: dict[str, Any] = {
    "expand": True,
    "print_time": False,
    "record_time": True,
    "error_on_fail": False,
    "calc_lam_p": False,
}
MERIT_PENALTY = 10.0  # weight of the violations in `merit` (as Posture-v0's default penalty)
TIMING_KEYS = ("status", "iterations", "solve_time_s", "ipopt_time_s", "linear_solver")  # a failed warm attempt's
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
    mumps_warm_solver: ca.Function | None = None  # MUMPS's warm instance, when the warm one is the LDLᵀ's: built
    # on the first LDLᵀ warm solve that fails, then kept
    fg: ca.Function | None = None  # (w, p) -> (f, g), built on the first `merit` call, then kept
    merit_fn: ca.Function | None = None  # (w, p, bounds, penalty) -> merit, built with `fg`
    jit: bool = False
    warm_linear_solver: str | None = None  # `solvers.linear.warm_linear_options`' choice; None: its default
    warm_linear: str = ""  # the warm instance's linear solver once built: "ldl" or "mumps"
    warm_choice: str = ""  # the choice it was built for ("auto", "ldl", "mumps": `warm_linear_solver` resolved)
    warm_options: dict[str, Any] | None = None  # IPOPT's options of the warm instance, once built
    mumps_warm_options: dict[str, Any] | None = None  # and of MUMPS's warm instance, once built


def nlpsol(nlp: NLPLayout, ipopt: dict[str, Any], *, jit: bool = False) -> ca.Function:
    """An IPOPT instance for `nlp` (SX expanded, IPOPT's timing recorded, a failure is a status). With `jit`, its
    functions are compiled to C (`JIT_OPTIONS`) when a compiler is found and compiles them; otherwise, without a
    word, the interpreted instance: JIT changes the time, never the result."""
    problem = {"x": nlp.w, "p": nlp.p, "f": nlp.f, "g": nlp.g}
    opts = {**NLPSOL_OPTIONS, "ipopt": ipopt}
    if jit and c_compiler() is not None:
        try:
            return ca.nlpsol("posture", "ipopt", problem, {**opts, **JIT_OPTIONS})
        except RuntimeError:  # the compiler failed: fall back on the interpreted instance
            pass
    return ca.nlpsol("posture", "ipopt", problem, opts)


def build_stage(
    nlp: N, options: dict[str, Any], *, jit: bool = False, warm_linear_solver: str | None = None
) -> IpoptStage[N]:
    """The stage of `nlp` with its cold instance built now (IPOPT `options`, e.g. `DEFAULT_IPOPT`; `jit`: see
    `nlpsol`; `warm_linear_solver`: the warm instance's, see `warm_solver`)."""
    check_linear_solver(warm_linear_solver)
    return IpoptStage(nlp, options, nlpsol(nlp, options, jit=jit), jit=jit, warm_linear_solver=warm_linear_solver)


def warm_solver(stage: IpoptStage[Any]) -> ca.Function:
    """The stage's second IPOPT instance, with `WARM_IPOPT` (built once, on first use; not an NLP build). Its
    KKT systems are factored by the project's LDLᵀ where `stage.warm_linear_solver` asks for it ("auto", the
    default: when it compiles here; `solvers.linear`), by MUMPS otherwise, or by the caller's own
    `linear_solver` when the stage's options name one. `stage.warm_linear` says which."""
    if stage.warm_solver is None:
        stage.warm_choice = check_linear_solver(stage.warm_linear_solver)
        linear = {} if "linear_solver" in stage.options else warm_linear_options(stage.warm_choice)
        stage.warm_linear = "ldl" if linear else str(stage.options.get("linear_solver", "mumps"))
        stage.warm_options = {**stage.options, **WARM_IPOPT, **_mumps_extra(stage, stage.warm_linear), **linear}
        stage.warm_solver = nlpsol(stage.nlp, stage.warm_options, jit=stage.jit)
    return stage.warm_solver


def _mumps_extra(stage: IpoptStage[Any], linear: str) -> dict[str, Any]:
    """`MUMPS_WARM_IPOPT` for a warm instance of MUMPS (IPOPT's default, not a caller's own linear solver)."""
    return MUMPS_WARM_IPOPT if linear == "mumps" and "linear_solver" not in stage.options else {}


def warm_instance(stage: IpoptStage[Any], predicted: bool) -> tuple[ca.Function, str]:
    """(the warm instance, its linear solver's name) for a warm start: the LDLᵀ's when the stage has one and the
    choice is "ldl", or "auto" and the start `predicted` (measured on 1 200 learned starts: the same success,
    best optima as often or more, 0.64× MUMPS's time; on 1 200 neighbours one best optimum fewer, so their
    default stays MUMPS, docs/speed.md); MUMPS's otherwise."""
    solver = warm_solver(stage)
    if stage.warm_linear == "ldl" and not predicted and stage.warm_choice == "auto":
        return mumps_warm_solver(stage), "mumps"
    return solver, stage.warm_linear


def mumps_warm_solver(stage: IpoptStage[Any]) -> ca.Function:
    """The stage's warm instance with MUMPS (`WARM_IPOPT`, `MUMPS_WARM_IPOPT`): the retry of a failed LDLᵀ warm
    solve (built once, on first use)."""
    if stage.mumps_warm_solver is None:
        stage.mumps_warm_options = {**stage.options, **WARM_IPOPT, **_mumps_extra(stage, "mumps")}
        stage.mumps_warm_solver = nlpsol(stage.nlp, stage.mumps_warm_options, jit=stage.jit)
    return stage.mumps_warm_solver


def merit_function(stage: IpoptStage[Any]) -> ca.Function:
    """The stage's function (w, p) -> (f, g) of `violations`, and beside it (`stage.merit_fn`) the merit's
    (w, p, lbx, ubx, lbg, ubg, penalty) -> f + penalty · Σ violations (both built once, on first use)."""
    if stage.fg is None or stage.merit_fn is None:
        nlp = stage.nlp
        stage.fg = ca.Function("fg", [nlp.w, nlp.p], [nlp.f, nlp.g])
        lbx, ubx = ca.SX.sym("lbx", nlp.w.numel()), ca.SX.sym("ubx", nlp.w.numel())
        lbg, ubg = ca.SX.sym("lbg", nlp.g.numel()), ca.SX.sym("ubg", nlp.g.numel())
        penalty = ca.SX.sym("penalty")
        over = ca.fmax(ca.fmax(lbg - nlp.g, nlp.g - ubg), 0)
        out = ca.fmax(ca.fmax(lbx - nlp.w, nlp.w - ubx), 0)
        value = nlp.f + penalty * (ca.sum1(over) + ca.sum1(out))
        names = ["w", "p", "lbx", "ubx", "lbg", "ubg", "penalty"]
        outputs = [value, ca.sum1(nlp.g)]  # fmax drops a NaN row: the sum of g says whether g is finite
        stage.merit_fn = ca.Function(
            "merit", [nlp.w, nlp.p, lbx, ubx, lbg, ubg, penalty], outputs, names, ["merit", "g_sum"]
        )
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
    (normalised units): a cheap score (one compiled call, no solve) to choose between candidate starts. NaN
    where `x` or g is not finite."""
    merit_function(stage)
    assert stage.merit_fn is not None
    x = np.asarray(x, dtype=float).reshape(-1)
    if not np.all(np.isfinite(x)):
        return math.nan
    nlp = stage.nlp
    run = _call_buffer(stage.merit_fn)
    run({"w": x, "p": p, "lbx": nlp.lbx, "ubx": nlp.ubx, "lbg": nlp.lbg, "ubg": nlp.ubg, "penalty": penalty})
    if not math.isfinite(float(run.res["g_sum"][0])):
        return math.nan
    return float(run.res["merit"][0])


def run_stage(
    stage: IpoptStage[Any],
    x0: np.ndarray,
    p: np.ndarray,
    lam: dict[str, np.ndarray] | None,
    start: str,
    *,
    predicted: bool = False,
) -> dict[str, Any]:
    """One stage: the warm instance when `lam` is given (`warm_instance`: the LDLᵀ's for a `predicted` start under
    "auto"); when its solve fails, MUMPS's warm instance if the failed one was the LDLᵀ's (the path before it),
    then the cold one.

    Returns the result of `call` with "start" ("warm", "warm_fallback" or the given `start`) and "linear_solver";
    after a failed attempt "warm_attempt" (the failed warm solve's `TIMING_KEYS`; the first one's when two
    failed), with the iterations and times of every attempt summed.
    """
    cold_linear = str(stage.options.get("linear_solver", "mumps"))
    if lam is None:
        return call(stage.nlp, stage.solver, x0, p, {}) | {"start": start, "linear_solver": cold_linear}
    duals = {"lam_g0": lam["lam_g"], "lam_x0": lam["lam_x"]}
    solver, linear = warm_instance(stage, predicted)
    warm = call(stage.nlp, solver, x0, p, duals) | {"linear_solver": linear}
    if warm["success"]:
        return warm | {"start": "warm"}
    failed = [warm]
    if linear == "ldl":
        retry = call(stage.nlp, mumps_warm_solver(stage), x0, p, duals) | {"linear_solver": "mumps"}
        if retry["success"]:
            return _after(retry | {"start": "warm"}, failed)
        failed.append(retry)
    cold = call(stage.nlp, stage.solver, x0, p, {}) | {"linear_solver": cold_linear}
    return _after(cold | {"start": "warm_fallback"}, failed)


def _after(result: dict[str, Any], failed: list[dict[str, Any]]) -> dict[str, Any]:
    """`result` after the `failed` attempts: the first one's `TIMING_KEYS` as "warm_attempt", every cost summed."""
    return result | {
        "warm_attempt": {key: failed[0][key] for key in TIMING_KEYS},
        "iterations": result["iterations"] + sum(f["iterations"] for f in failed),
        "solve_time_s": result["solve_time_s"] + sum(f["solve_time_s"] for f in failed),
        "ipopt_time_s": result["ipopt_time_s"] + sum(f["ipopt_time_s"] for f in failed),
    }


class _CallBuffer:
    """One solver's low-overhead call (CasADi's `Function.buffer()`): its inputs and outputs are numpy arrays
    bound once, so a call copies the numbers in place instead of converting each argument to a CasADi matrix
    (about 30 µs an argument) and each output back. The results are the same numbers as the keyword call's.
    One per solver and thread (a buffer holds one evaluation's memory)."""

    def __init__(self, solver: ca.Function) -> None:
        self.buffer, self.evaluate = solver.buffer()
        self.args = {name: np.zeros(solver.nnz_in(i)) for i, name in enumerate(solver.name_in())}
        self.res = {name: np.zeros(solver.nnz_out(i)) for i, name in enumerate(solver.name_out())}
        for i, a in enumerate(self.args.values()):
            self.buffer.set_arg(i, memoryview(a))
        for i, a in enumerate(self.res.values()):
            self.buffer.set_res(i, memoryview(a))

    def __call__(self, values: Mapping[str, Any]) -> float:
        """Evaluate with `values` by input name (absent inputs: zeros); the compiled call's time [s]. The
        outputs are then in `res` (overwritten by the next call)."""
        for name, a in self.args.items():
            v = values.get(name)
            a[:] = 0.0 if v is None else v
        t0 = time.perf_counter()
        self.evaluate()
        return time.perf_counter() - t0


def _call_buffer(solver: ca.Function) -> _CallBuffer:
    """The calling thread's `_CallBuffer` of `solver` (made on its first call there, then kept with it)."""
    buffers = getattr(solver, "_mol_buffers", None)
    if buffers is None:
        buffers = solver._mol_buffers = {}
    key = threading.get_ident()
    if key not in buffers:
        buffers[key] = _CallBuffer(solver)
    return buffers[key]


def _block_maxima(viol: np.ndarray, layout: BlockLayout) -> dict[str, float]:
    """The largest entry of `viol` in each of `layout`'s blocks: one `reduceat` when the blocks tile `viol` in
    order (as a built NLP's do; checked once per layout, `BlockLayout.memo`), else block by block."""
    starts = layout.memo("tiled_starts", _tiled_starts)
    if starts is not None and starts.size and layout.size == viol.size:
        return dict(zip(layout.blocks, np.maximum.reduceat(viol, starts).tolist(), strict=True))
    return {name: float(viol[sl].max()) for name, sl in layout.blocks.items()}


def _tiled_starts(layout: BlockLayout) -> np.ndarray | None:
    """The first index of each block when the blocks are non-empty and tile 0..size in order, else None."""
    slices = list(layout.blocks.values())
    bounds = [0, *(sl.stop for sl in slices)]
    tiled = all(sl.start == a and sl.stop > a for sl, a in zip(slices, bounds, strict=False))
    return np.array(bounds[:-1]) if tiled and bounds[-1] == layout.size else None


def call(
    nlp: NLPLayout, solver: ca.Function, x0: np.ndarray, p: np.ndarray, duals: dict[str, np.ndarray]
) -> dict[str, Any]:
    """One IPOPT call: x, status, success (IPOPT's and max residual ≤ `RESIDUAL_TOL` and x finite),
    iterations, solve_time_s (wall, this process), ipopt_time_s (the solver's compiled call: IPOPT and
    CasADi's C++ layer, without Python's argument handling), objective, max_residual, residuals per constraint
    block, and the multipliers lam_g, lam_x (`duals`: lam_g0, lam_x0, the warm start's)."""
    t0 = time.perf_counter()
    run = _call_buffer(solver)
    values = {"x0": x0, "p": p, "lbx": nlp.lbx, "ubx": nlp.ubx, "lbg": nlp.lbg, "ubg": nlp.ubg, **duals}
    solver_s = run(values)
    stats = run.buffer.stats()
    dt = time.perf_counter() - t0
    r = run.res
    x, g = r["x"].copy(), r["g"]
    viol = np.maximum(np.maximum(nlp.lbg - g, g - nlp.ubg), 0.0)
    max_res = float(viol.max()) if viol.size else 0.0
    ok = bool(stats.get("success", False)) and max_res <= RESIDUAL_TOL and bool(np.all(np.isfinite(x)))
    return {
        "x": x,
        "status": str(stats.get("return_status", "unknown")),
        "success": ok,
        "iterations": int(stats.get("iter_count", 0)),
        "solve_time_s": dt,
        "ipopt_time_s": solver_s,
        "objective": float(r["f"][0]),
        "max_residual": max_res,
        "residuals": _block_maxima(viol, nlp.constraints),
        "lam_g": r["lam_g"].copy(),
        "lam_x": r["lam_x"].copy(),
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
