"""Jobs and the worker side of `solvers.batch`: `SolveJob`, result records, and the per-process problem cache.

Everything here runs in a worker too (`solve_chunk` is the unit of work of every backend), so it imports only
numpy and `solvers`, and a job or a result holds plain JSON values (no CasADi object is ever pickled).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from solvers.errors import InvalidJobError, MolEnvError

KEEP_FIELDS = ("x", "multipliers", "solution")


@dataclass(frozen=True)
class SolveJob:
    """One solve. JSON-able (`to_dict` / `from_dict`) and picklable; it holds no CasADi object.

    Attributes:
        id: unique within a job list (str or int); results carry it.
        task: the task as `Task.to_dict()` (SI units, world frame).
        variant: "I", "II" or "III".
        seed: seed of the random start; required (an int) when `init` is None, so that the run is reproducible.
        init: a flat normalised solver vector of a stage's layout (see `PostureProblem.solve`), or None for a
            random start.
        weights: `ObjectiveWeights` fields (eq. 8), or None for the defaults.
        friction: "inscribed" or "paper".
        torque_limits: False, True (each limb's limit on its joint moments) or "joints" (each joint within its
            effort; a URDF robot is then loaded with its per-joint efforts), as `PostureProblem` takes it.
        ipopt_options: overrides of `solvers.problem.DEFAULT_IPOPT` (e.g. {"max_iter": 50}).
        robot: the robot, as `solvers.robots.load_robot` takes it: "coman" (embedded), a catalog name ("g1",
            "talos", ...) or a URDF path; each worker loads it once (the catalog caches the file's reading).
        model: the formulation, "vector" (`PostureProblem`) or "joint" (the joint-space baseline); an `init`
            is a vector of that model's NLP.
        init_lam_g, init_lam_x: IPOPT's multipliers for `init`'s stage (both or neither): a warm start.
        guess_source: when set, `init` (with its multipliers) is a predicted start (`solvers.starts`) from this
            source ("learned", "knn", ...): if it fails, the random start of `seed` is solved (`fallback`), and
            the result records the guess (`result_record`).
        fallback: with `guess_source`, fall back on the random start of `seed` when the guess fails.
    """

    id: str | int
    task: dict[str, Any]
    variant: str = "II"
    seed: int | None = None
    init: list[float] | None = None
    weights: dict[str, Any] | None = None
    friction: str = "inscribed"
    torque_limits: bool | str = False
    ipopt_options: dict[str, Any] | None = None
    robot: str = "coman"
    model: str = "vector"
    init_lam_g: list[float] | None = None
    init_lam_x: list[float] | None = None
    guess_source: str | None = None
    fallback: bool = True

    @classmethod
    def make(cls, id: str | int, task: Any, variant: str = "II", seed: int | None = None, **kwargs: Any) -> SolveJob:
        """A job from a `Task` (or its dict), an optional `ObjectiveWeights` and an optional init array."""
        if hasattr(task, "to_dict"):
            task = task.to_dict()
        if hasattr(kwargs.get("weights"), "to_dict"):
            kwargs["weights"] = kwargs["weights"].to_dict()
        for key in ("init", "init_lam_g", "init_lam_x"):
            if kwargs.get(key) is not None:
                kwargs[key] = [float(v) for v in np.asarray(kwargs[key], dtype=float).reshape(-1)]
        return cls(id=id, task=task, variant=variant, seed=seed, **kwargs)

    def to_dict(self) -> dict[str, Any]:
        """The job as a dict of its fields; nested values (the task dict) are shared, not copied."""
        return {name: getattr(self, name) for name in self.__dataclass_fields__}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> SolveJob:
        unknown = set(data) - set(cls.__dataclass_fields__)
        if unknown or "id" not in data or "task" not in data:
            raise InvalidJobError(
                f"a job needs 'id' and 'task' and no keys but {list(cls.__dataclass_fields__)}; got {sorted(data)}",
                data.get("id"),
            )
        return cls(**data)

    def problem_key(self, task: Any = None) -> str:
        """What a built problem depends on: equal keys share one `PostureProblem` in a worker. `task`: this job's
        task as a `Task`, when the caller has it already."""
        from solvers import Task

        structure = (task or Task.from_dict(self.task)).structure
        parts = [
            self.model,
            self.robot,
            structure,
            self.variant,
            self.weights,
            self.friction,
            self.torque_limits,
            self.ipopt_options,
        ]
        return json.dumps(parts, sort_keys=True)


def random_start_jobs(
    tasks: Sequence[Any], trials: int, variant: str = "II", first_seed: int = 0, **kwargs: Any
) -> list[SolveJob]:
    """`trials` random-start jobs per task, seeds first_seed … first_seed + trials − 1, ids "task/variant/seed".
    The jobs of one task share one task dict (so that `check_jobs` and the workers convert it once)."""
    dicts = [task.to_dict() for task in tasks]
    return [
        SolveJob.make(f"{task.name}/{variant}/{seed}", d, variant, seed, **kwargs)
        for task, d in zip(tasks, dicts, strict=True)
        for seed in range(first_seed, first_seed + trials)
    ]


# -- the worker side (runs in each worker process) ---------------------------------------------------------
_PROBLEMS: dict[str, Any] = {}  # problem_key -> PostureProblem, one cache per worker process


def _problem(job: SolveJob, task: Any) -> Any:
    from solvers.problem import make_problem
    from solvers.robots import load_robot

    key = job.problem_key(task)
    if key not in _PROBLEMS:
        _PROBLEMS[key] = make_problem(
            load_robot(job.robot, joint_efforts=job.torque_limits == "joints"),
            task,
            job.variant,  # type: ignore[arg-type]
            model=job.model,
            weights=None if job.weights is None else _weights(job.weights),
            friction=job.friction,  # type: ignore[arg-type]
            torque_limits=job.torque_limits,
            ipopt_options=job.ipopt_options,
        )
    return _PROBLEMS[key]


def _weights(d: Mapping[str, Any]) -> Any:
    from solvers import ObjectiveWeights

    d = dict(d)
    if "alpha" in d:
        d["alpha"] = tuple(d["alpha"])
    return ObjectiveWeights(**d)


def _finite(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def result_record(job: SolveJob, sol: Any, keep: Sequence[str] = ()) -> dict[str, Any]:
    """The JSON-able result of `job` solved as `sol` (a `Solution`).

    Always: id, task (name), variant, seed, status, success, objective (normalised, eq. 8; None when not
    finite), iterations, solve_time_s (wall time in the solver calls [s]), ipopt_time_s (the compiled solver
    calls' wall time summed over stages [s], `Solution.ipopt_time_s`; None when not reported), max_residual
    (normalised), start, and the SI posture: base [m], torso_frame (rows e1, e2, e3) and joints {limb: [root,
    middle, end] [m]}.
    With `keep`: "x" (the final stage's normalised solver vector), "multipliers" ("lam_g", "lam_x"),
    "solution" (`Solution.to_dict()`).
    """
    ipopt = [sol.ipopt_time_s] if sol.stages or sol.guess is not None else []  # with a guess's failed attempts
    rec: dict[str, Any] = {
        "id": job.id,
        "task": sol.task,
        "variant": job.variant,
        "seed": job.seed,
        "status": sol.status,
        "success": bool(sol.success),
        "objective": _finite(sol.objective),
        "iterations": int(sol.iterations),
        "solve_time_s": float(sol.solve_time_s),
        "ipopt_time_s": _finite(sum(ipopt)) if ipopt else None,
        "max_residual": _finite(sol.max_residual),
        "start": sol.start,
        "base": sol.base.tolist(),
        "torso_frame": sol.torso_frame.tolist(),
        "joints": {n: limb.joints.tolist() for n, limb in sol.limbs.items()},
    }
    if sol.guess is not None:
        rec["guess"] = sol.guess
    if "x" in keep:
        rec["x"] = None if sol.x is None else sol.x.tolist()
    if "multipliers" in keep:
        rec["lam_g"] = None if sol.lam_g is None else sol.lam_g.tolist()
        rec["lam_x"] = None if sol.lam_x is None else sol.lam_x.tolist()
    if "solution" in keep:
        rec["solution"] = json.loads(json.dumps(sol.to_dict(), default=_jsonable))
    return json.loads(json.dumps(rec, default=_jsonable))  # NaN in a vector becomes an error here, not in a file


def _jsonable(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"{type(o).__name__} is not JSON serialisable")


def solve_job(job: SolveJob, keep: Sequence[str] = (), task: Any = None) -> dict[str, Any]:
    """Solve one job in this process (with the per-process problem cache) and return its result record.
    `task`: the job's task as a `Task`, when the caller has converted it already.

    A solver failure is a record with "success": false; a `MolEnvError` raised by the solve (which
    `check_jobs` should have caught before) is a record with status "error: ..." and the message in "error".
    """
    from solvers import Task

    try:
        task = task or Task.from_dict(job.task)
        from solvers.starts import InitialGuess

        problem = _problem(job, task)
        if job.init is None:
            sol = problem.solve(task=task, init="random", seed=job.seed)
        elif job.guess_source is not None:
            guess = InitialGuess(np.asarray(job.init, dtype=float), *_multipliers(job), source=job.guess_source)
            sol = problem.solve(task=task, init=guess, seed=job.seed, fallback=job.fallback)
        else:
            lam = _multipliers(job)
            init_multipliers = None if lam[0] is None else {"lam_g": lam[0], "lam_x": lam[1]}
            sol = problem.solve(task=task, init=np.asarray(job.init), seed=job.seed, init_multipliers=init_multipliers)
    except MolEnvError as e:
        return {"id": job.id, "task": job.task.get("name"), "variant": job.variant, "seed": job.seed,
                "status": f"error: {type(e).__name__}", "success": False, "error": str(e)}  # fmt: skip
    return result_record(job, sol, keep)


def _multipliers(job: SolveJob) -> tuple[np.ndarray | None, np.ndarray | None]:
    if job.init_lam_g is None:
        return None, None
    return np.asarray(job.init_lam_g, dtype=float), np.asarray(job.init_lam_x, dtype=float)


def solve_chunk(job_dicts: list[dict[str, Any]], keep: Sequence[str]) -> list[dict[str, Any]]:
    """Solve a chunk of jobs (given as dicts) in job order: the unit of work of every backend. Jobs that share
    one task dict object (pickling keeps that sharing within a chunk) convert it to a `Task` once."""
    from solvers import Task

    tasks: dict[int, Any] = {}  # id(task dict) -> Task; the dicts live in job_dicts throughout
    out = []
    for d in job_dicts:
        job = SolveJob.from_dict(d)
        try:
            task = tasks.get(id(job.task)) or tasks.setdefault(id(job.task), Task.from_dict(job.task))
        except MolEnvError:
            task = None  # solve_job reports it
        out.append(solve_job(job, keep, task))
    return out


# -- checks before any work ---------------------------------------------------------------------------------
def check_jobs(jobs: Sequence[SolveJob]) -> None:
    """Raise `InvalidJobError` (or the task's `InvalidTaskError`) for the first malformed job, before any solve:
    duplicate ids, a task that is not a valid task file, unknown variant/friction/robot, bad weights, a random
    start without an int seed, an init that is not finite or has the size of no stage of its problem."""
    from solvers import Task, build_posture_nlp, validate_task
    from solvers.nlp.joint_torques import stage_torque_limits
    from solvers.robots import load_robot

    robots: dict[str, Any] = {}  # job.robot -> RobotModel, each read once
    seen: set[Any] = set()
    sizes: dict[str, list[int]] = {}
    tasks: dict[tuple[int, str], Any] = {}  # (id(task dict), robot) -> checked Task; the dicts live in `jobs`
    probed: dict[str, str | None] = {}
    for job in jobs:
        if not isinstance(job, SolveJob):
            raise InvalidJobError(f"jobs must be SolveJob objects, got {type(job).__name__}")
        jid = job.id

        def bad(msg: str, jid: Any = jid) -> InvalidJobError:
            return InvalidJobError(f"job {jid!r}: {msg}", jid)

        if not isinstance(jid, (str, int)) or isinstance(jid, bool):
            raise bad("id must be a str or an int")
        if jid in seen:
            raise bad("duplicate id; every job needs its own")
        seen.add(jid)
        if not isinstance(job.robot, str):
            raise bad(f"robot must be a robot name or a URDF path (a str), got {job.robot!r}")
        if job.robot not in robots:
            try:
                robots[job.robot] = load_robot(job.robot)
            except MolEnvError as e:
                raise bad(f"robot {job.robot!r}: {e}") from None
        robot = robots[job.robot]
        if job.variant not in ("I", "II", "III"):
            raise bad(f"variant must be 'I', 'II' or 'III', got {job.variant!r}")
        if job.model not in ("vector", "joint"):
            raise bad(f"model must be 'vector' or 'joint', got {job.model!r}")
        if job.friction not in ("inscribed", "paper"):
            raise bad(f"friction must be 'inscribed' or 'paper', got {job.friction!r}")
        if not (isinstance(job.torque_limits, bool) or job.torque_limits == "joints"):
            raise bad(f"torque_limits must be False, True or 'joints', got {job.torque_limits!r}")
        task = tasks.get((id(job.task), job.robot))
        if task is None:
            task = Task.from_dict(job.task)
            validate_task(task, robot)
            try:
                json.dumps(job.task, allow_nan=False)
            except (TypeError, ValueError) as e:
                raise bad(f"task is not JSON-able ({e})") from None
            tasks[(id(job.task), job.robot)] = task
        try:
            weights = None if job.weights is None else _weights(job.weights)
        except TypeError as e:
            raise bad(f"weights: {e}") from None
        if job.ipopt_options is not None:
            problem = _ipopt_problem(job.ipopt_options, probed)
            if problem:
                raise bad(f"ipopt_options: {problem}")
        try:
            json.dumps([job.id, job.seed, job.weights, job.ipopt_options], allow_nan=False)
        except (TypeError, ValueError) as e:
            raise bad(f"is not JSON-able ({e})") from None
        needs_seed = job.init is None or (job.guess_source is not None and job.fallback)
        if needs_seed and (not isinstance(job.seed, int) or isinstance(job.seed, bool)):
            what = "a random start" if job.init is None else "a guess with a random fallback"
            raise bad(f"{what} needs an int seed (results must be reproducible)")
        if job.init is None:
            if job.init_lam_g is not None or job.init_lam_x is not None or job.guess_source is not None:
                raise bad("init_lam_g, init_lam_x and guess_source need an init vector")
            continue
        if (job.init_lam_g is None) != (job.init_lam_x is None):
            raise bad("give both init_lam_g and init_lam_x (a warm start), or neither")
        x0 = np.asarray(job.init, dtype=float).reshape(-1)
        key = job.problem_key(task)
        if key not in sizes:
            kw = {"weights": weights} if weights is not None else {}
            stages = {"I": [True], "II": [False], "III": [False, True]}[job.variant]
            build = build_posture_nlp if job.model == "vector" else _joint_builder()

            def limits(jl: bool, job: SolveJob = job) -> Any:
                return stage_torque_limits(job.torque_limits, job.variant, jl)  # type: ignore[arg-type]

            nlps = [
                build(robot, task, joint_limits=jl, friction=job.friction, torque_limits=limits(jl), **kw)  # type: ignore[arg-type]
                for jl in stages
            ]
            sizes[key] = [(nlp.n_variables, nlp.n_constraints) for nlp in nlps]
        n_vars = [n for n, _ in sizes[key]]
        if x0.size not in n_vars or not np.all(np.isfinite(x0)):
            raise bad(
                f"init must hold the finite variables of a stage ({' or '.join(map(str, n_vars))} numbers), "
                f"got {x0.size}"
            )
        if job.init_lam_g is not None:
            n_g = sizes[key][n_vars.index(x0.size)][1]
            for name, values, n in (("init_lam_g", job.init_lam_g, n_g), ("init_lam_x", job.init_lam_x, x0.size)):
                lam = np.asarray(values, dtype=float).reshape(-1)
                if lam.size != n or not np.all(np.isfinite(lam)):
                    raise bad(f"{name} must hold {n} finite numbers for init's stage, got {lam.size}")


def _joint_builder() -> Any:
    """The joint-space NLP builder (imported on demand: `solvers.joint` imports `solvers.problem`)."""
    from solvers.joint.nlp import build_joint_nlp

    return build_joint_nlp


def _ipopt_problem(options: Any, probed: dict[str, str | None]) -> str | None:
    """What is wrong with IPOPT options (an unknown name, a value of the wrong type), or None; found by building
    IPOPT on a one-variable NLP (about 1 ms), once per distinct option set."""
    if not isinstance(options, dict):
        return "must be a dict of IPOPT option names to values"
    try:
        key = json.dumps(options, sort_keys=True, allow_nan=False)
    except (TypeError, ValueError) as e:
        return f"must be JSON-able ({e})"
    if key not in probed:
        import casadi as ca

        x = ca.SX.sym("x")
        try:
            opts = {"ipopt": {**options, "print_level": 0, "sb": "yes"}, "print_time": False}
            ca.nlpsol("probe", "ipopt", {"x": x, "f": x**2}, opts)
            probed[key] = None
        except RuntimeError as e:
            probed[key] = str(e).strip().splitlines()[-1].split(": ", 1)[-1]
    return probed[key]
