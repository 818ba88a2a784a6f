"""Start selection: what a `PostureProblem.solve` starts from, and which of its runs it keeps.

    guess = InitialGuess(x, lam_g, lam_x, source="learned")      # a stage's normalised vector (+ multipliers)
    sol = problem.solve(task=task, init=[guess, other], seed=0)   # picks one by merit, falls back on random
    sol = problem.solve(task=task, init=predictor, seed=0)        # anything with `guesses(problem, task)`
    sol = problem.solve(task=task, init="learned", seed=0)        # a named provider (entry points, below)
    sols = problem.solve_batch(tasks, init="learned", seeds=seeds)  # one batched prediction for all of them
    sol.guess                                                     # what was tried, chosen, and whether it fell back

`PostureProblem.solve` calls `plan_starts` once. The plan lists the starts to solve (`StartPlan.attempts`) and
the start to solve if they all fail (`StartPlan.fallback`); the problem runs its stages from each, and
`StartPlan.outcome` says which run is the result, with its status, start label and `Solution.guess`. This module
never solves: it reads the problem's stages and formulation, and hands the problem to a guess provider.

Starts (`Solution.start`): "random" (the paper's random start of `seed`, the formulation's `random_start`),
"cold" (a given primal point: a `Solution` without fitting multipliers, or a flat array), "warm" (a primal point
with IPOPT's multipliers), and after the run "warm_fallback" (the warm solve failed, the cold one ran) or
"random_fallback" (a predicted start failed, the random one ran).

A guess holds a flat normalised vector of one stage's layout (stage II's, or the joint-limited stage's, which
has the knee/elbow axes; for variant III the latter starts directly at the joint-limited stage) and optionally
IPOPT's multipliers for that stage, which put the solve on the warm path.

Choosing (`select`):

* "merit" (default): the candidate with the lowest merit f + 10·(constraint and bound violations) at its start
  point (`solvers.ipopt.merit`, about 20 µs each, no solve) is solved; the default start (the random start of
  `seed`) is in the set when `fallback` is on, so a prediction that looks worse than it is not solved at all
  (`Solution.guess["selected"]` is then "default");
* "all": every candidate is solved and the best successful result is kept (its iterations and times are the sum
  over all candidates: the cost of solving them one after another); the default start is then only the
  fallback, so the result is never worse in success than it, but may be in objective.

Merits are compared on the first stage's variables, where the default start lives: a candidate of variant III's
joint-limited stage is read there by block names. `predict_time_s` counts the provider's prediction and the
merit selection; a named provider's loading (once per process) is not in it. Without a seed the default start
is drawn once, with a fresh seed, for both its merit and its solve.

Fallback: if the chosen candidate (or every candidate with "all") fails, the default start is solved, the
result's `start` is "random_fallback", its `status` says which start failed, and its iterations and times
include the failed attempt. So a predicted start is never worse in success than a random one, and what the
failure cost is counted.

Never refused: a provider that cannot serve the task, problem or robot (`GuessUnavailableError`: a structure,
formulation or robot its model was not trained for) leaves the default start to be solved; `start` is then
"random_fallback", `guess["unavailable"]` and the status say why. `strict=True` raises the error instead.

Named providers: `init="<name>"` loads the provider registered under that name in the entry-point group
`mol_env.guess_providers` (a callable robot → provider; the package registers "learned", "knn" and "rl", the
shipped models of `training`), once per process. `solvers` itself imports nothing of `training`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from importlib.metadata import entry_points
from typing import Any, Literal, Protocol, runtime_checkable

import numpy as np

from solvers.assembly import Outcome
from solvers.errors import GuessUnavailableError, MolEnvError
from solvers.ipopt import IpoptStage, checked_multipliers, merit
from solvers.nlp.base import PostureNLP
from solvers.nlp.formulation import Formulation
from solvers.robots.model import RobotModel, robot_fingerprint
from solvers.solution import Solution
from solvers.tasks.task import Task

Select = Literal["merit", "all"]
PROVIDER_GROUP = "mol_env.guess_providers"
RANDOM_NAME = "random"


@dataclass(frozen=True)
class InitialGuess:
    """A start for one stage of a posture NLP.

    Attributes:
        x: the flat normalised decision vector of a stage's layout.
        lam_g, lam_x: IPOPT's multipliers of that stage's constraints and bounds, or None (a primal start).
        source: what made it ("learned", "knn", "rl", ...), recorded in `Solution.guess`.
    """

    x: np.ndarray
    lam_g: np.ndarray | None = None
    lam_x: np.ndarray | None = None
    source: str = "guess"

    @property
    def multipliers(self) -> dict[str, np.ndarray] | None:
        if self.lam_g is None or self.lam_x is None:
            return None
        return {"lam_g": np.asarray(self.lam_g, dtype=float), "lam_x": np.asarray(self.lam_x, dtype=float)}


@dataclass(frozen=True)
class Prediction:
    """A provider's candidates for one task, predicted elsewhere, e.g. for many tasks in one batched call
    (`predict_many`): `init=Prediction(...)` is solved as `init=provider` would be, and `predict_time_s` [s]
    is this task's share of the prediction's time."""

    guesses: Sequence[InitialGuess]
    source: str
    predict_time_s: float = 0.0


class StagedProblem(Protocol):
    """What start selection reads of a problem (`solvers.problem.PostureProblem`)."""

    robot: RobotModel
    formulation: Formulation
    stages: list[IpoptStage[PostureNLP]]


@runtime_checkable
class GuessProvider(Protocol):
    """Anything that proposes starts for a task: a learned model, a nearest-neighbour memory, a policy."""

    def guesses(self, problem: Any, task: Task) -> Sequence[InitialGuess]:
        """One or more candidate starts for `task` on `problem`'s stages (a `PostureProblem`), best first."""
        ...


class SolvedRun(Protocol):
    """What `StartPlan.outcome` reads of a run of the stages from one start."""

    success: bool
    objective: float
    status: str
    stages: list[dict[str, Any]]


@dataclass(frozen=True)
class Start:
    """One start: the index of the first stage to run, its primal vector, multipliers or None, its label, and
    whether a provider predicted it (`predicted`: its warm solve may take the LDLᵀ, `solvers.ipopt.run_stage`)."""

    stage: int
    x: np.ndarray
    multipliers: dict[str, np.ndarray] | None
    label: str
    predicted: bool = False


@dataclass(frozen=True)
class StartPlan:
    """The starts of one solve (see the module docstring), and how to read its runs."""

    attempts: list[Start]
    fallback: Start | None = None
    guess: dict[str, Any] | None = None  # `Solution.guess` of predicted starts, before the runs; else None
    tried: list[int] = field(default_factory=list)  # candidate index of each attempt
    timings: dict[str, float] = field(default_factory=dict)  # predicted starts: predict_s, select_s [s]
    unavailable: str | None = None  # why the predicted start is not there (the default start stands in)

    def needs_fallback(self, runs: Sequence[SolvedRun]) -> bool:
        """Whether the fallback start must run after `runs` (one per attempt): none of them succeeded."""
        return self.fallback is not None and not any(r.success for r in runs)

    def outcome(self, runs: Sequence[SolvedRun]) -> Outcome:
        """The run to keep among `runs` (one per attempt, then the fallback's if it ran)."""
        if self.guess is None:
            return Outcome(0)
        if self.unavailable is not None:
            status = f"{runs[0].status} (random fallback: the {self.guess['source']} start {self.unavailable})"
            return _outcome(0, self.guess | {"total": _cost(runs)}, status, "random_fallback")
        n = len(self.attempts)
        ok = [k for k in range(n) if runs[k].success]
        best = min(ok, key=lambda k: runs[k].objective) if ok else 0
        info = dict(self.guess)
        if self.tried:
            info["selected"] = self.tried[best]
        if len(runs) == n:  # no fallback ran
            total = _cost(runs)
            return _outcome(best, info | {"total": total}, runs[best].status, None)
        info["fallback"] = True
        info["attempt"] = _cost(runs[:n]) | {"status": runs[best].status}
        status = f"{runs[n].status} (random fallback: the {info['source']} start ended with {runs[best].status})"
        return _outcome(n, info | {"total": _cost(runs)}, status, "random_fallback")


def _outcome(kept: int, info: dict[str, Any], status: str, start: str | None) -> Outcome:
    total = info["total"]
    return Outcome(kept, info, status, start, total["iterations"], total["solve_time_s"])


def _cost(runs: Sequence[SolvedRun]) -> dict[str, Any]:
    """Iterations and times [s] summed over `runs` (IPOPT's own time None when a stage did not report it)."""
    ipopt = [st.get("ipopt_time_s", math.nan) for r in runs for st in r.stages]
    total = float(sum(ipopt)) if ipopt else math.nan
    return {
        "iterations": int(sum(st["iterations"] for r in runs for st in r.stages)),
        "solve_time_s": float(sum(st["solve_time_s"] for r in runs for st in r.stages)),
        "ipopt_time_s": total if math.isfinite(total) else None,
    }


# -- the plan ---------------------------------------------------------------------------------------------
def plan_starts(
    problem: StagedProblem,
    task: Task,
    p: np.ndarray,
    init: Any,
    seed: int | None,
    multipliers: Mapping[str, Any] | None = None,
    *,
    select: Select = "merit",
    fallback: bool = True,
    strict: bool = False,
) -> StartPlan:
    """The starts of `problem.solve(task, init, seed, ...)` (`task` checked, `p` its parameter vector). A
    provider that cannot serve the task or robot (`GuessUnavailableError`) leaves the default start alone in
    the plan, with the reason, unless `strict`."""
    if is_guess_like(init):
        if multipliers is not None:
            raise MolEnvError("init_multipliers is for a flat-array init; an InitialGuess carries its own")
        if select not in ("merit", "all"):
            raise MolEnvError(f"select must be 'merit' or 'all', got {select!r}")
        t0 = time.perf_counter()
        try:
            candidates = candidates_of(init, problem, task)
        except GuessUnavailableError as e:
            if strict:
                raise
            return _default_plan(
                problem, task, seed, select, _source_of(init), time.perf_counter() - t0, f"is unavailable: {e}"
            )
        return _guess_plan(problem, task, p, candidates, seed, select, fallback)
    return StartPlan([given_start(problem, task, init, seed, multipliers)])


def _source_of(init: Any) -> str:
    """A name for a guess-like `init` in a status line."""
    if isinstance(init, str):
        return init
    return str(getattr(init, "source", None) or type(init).__name__)


def guess_record(
    source: str,
    select: Select,
    predict_s: float,
    *,
    candidates: int = 0,
    selected: str | None = None,
    tried: list[int] | None = None,
    merits: list[float] | None = None,
    default_merit: float | None = None,
    fallback: bool = False,
) -> dict[str, Any]:
    """`Solution.guess`: where the candidates came from (`source`) and how many, which was `selected` (None: set
    once solved; "default": the default start), the indices `tried`, their `merits` and the default start's,
    the `select` mode, the prediction and selection time [s], and whether the default start stood in
    (`fallback`)."""
    return {
        "source": source,
        "candidates": candidates,
        "selected": selected,
        "tried": tried or [],
        "merits": merits or [],
        "default_merit": default_merit,
        "select": select,
        "predict_time_s": predict_s,
        "fallback": fallback,
    }


def _default_plan(
    problem: StagedProblem, task: Task, seed: int | None, select: Select, source: str, spent_s: float, reason: str
) -> StartPlan:
    """The default start in place of a predicted start that is not there (`reason`, e.g. "is unavailable: ...")."""
    info = guess_record(source, select, spent_s, selected="default", fallback=True) | {"unavailable": reason}
    return StartPlan(
        [random_start(problem, task, seed)], None, info, timings={"predict_s": spent_s}, unavailable=reason
    )


def random_start(problem: StagedProblem, task: Task, seed: int | None) -> Start:
    """The paper's random start of `seed` on the first stage."""
    x = problem.formulation.random_start(problem.stages[0].nlp, problem.robot, task, np.random.default_rng(seed))
    return Start(0, x, None, "random")


def given_start(
    problem: StagedProblem, task: Task, init: Any, seed: int | None, multipliers: Mapping[str, Any] | None
) -> Start:
    """The start of a "random", `Solution` or flat-array `init` (see `PostureProblem.solve`)."""
    if isinstance(init, str):
        if init != RANDOM_NAME:  # other names are guess providers
            raise MolEnvError(f"init must be 'random', a Solution or a flat array, got {init!r}")
        if multipliers is not None:
            raise MolEnvError("init_multipliers needs a flat-array init, not a random start")
        return random_start(problem, task, seed)
    if isinstance(init, Solution):
        if multipliers is not None:
            raise MolEnvError("init_multipliers is for a flat-array init; a Solution carries its own")
        form = problem.formulation
        k = len(problem.stages) - 1 if form.starts_at_limits(init) else 0
        nlp = problem.stages[k].nlp
        same = form.layout_matches(init, nlp)
        x0 = init.x.copy() if same and init.x is not None else form.from_solution(nlp, problem.robot, init, False)
        lam = (
            {"lam_g": init.lam_g, "lam_x": init.lam_x}
            if same and init.lam_g is not None and init.lam_x is not None
            else None
        )
        return Start(k, x0, lam, "warm" if lam else "cold")
    x0 = np.asarray(init, dtype=float).reshape(-1)
    k = _stage_of(problem, x0, f", got shape {x0.shape}")
    if multipliers is None:
        return Start(k, x0, None, "cold")
    return Start(k, x0, checked_multipliers(problem.stages[k].nlp, multipliers), "warm")


def _stage_of(problem: StagedProblem, x: np.ndarray, what: str, finite: bool = True) -> int:
    """The index of the stage whose variables `x` holds (finite ones, with `finite`), or a `MolEnvError`."""
    sizes = [s.nlp.n_variables for s in problem.stages]
    if x.size not in sizes or (finite and not np.all(np.isfinite(x))):
        raise MolEnvError(
            f"an initial vector must hold the finite variables of a stage ({' or '.join(map(str, sizes))} "
            f"numbers){what}"
        )
    return sizes.index(x.size)


def _guess_plan(
    problem: StagedProblem,
    task: Task,
    p: np.ndarray,
    candidates: tuple[list[InitialGuess], str, float],
    seed: int | None,
    select: Select,
    fallback: bool,
) -> StartPlan:
    guesses, source, provider_s = candidates
    t0 = time.perf_counter()
    merits = [guess_merit(problem, p, g) for g in guesses]
    order = sorted(range(len(guesses)), key=lambda i: merits[i])
    tried = order[:1] if select == "merit" else order
    if seed is None:  # one draw for both the default's merit and its solve
        seed = int(np.random.SeedSequence().generate_state(1)[0] >> 1)
    default = random_start(problem, task, seed) if fallback else None
    default_m = merit(problem.stages[0], default.x, p) if default is not None else math.inf
    select_s = time.perf_counter() - t0
    predict_s = provider_s + select_s  # the prediction and its merit selection, as `choose_guess` counts
    info = guess_record(
        source,
        select,
        predict_s,
        candidates=len(guesses),
        tried=[int(i) for i in tried],
        merits=[float(m) for m in merits],
        default_merit=default_m if math.isfinite(default_m) else None,
    )
    timings = {"predict_s": provider_s, "select_s": select_s}
    if default is not None and select == "merit" and default_m < merits[order[0]]:  # the default looks better
        info |= {"selected": "default", "tried": [], "default_merit": default_m}
        return StartPlan([default], None, info, timings=timings)
    attempts = [_guess_start(problem, guesses[i]) for i in tried]
    return StartPlan(attempts, default, info, tried, timings)


def _guess_start(problem: StagedProblem, guess: InitialGuess) -> Start:
    x = np.asarray(guess.x, dtype=float).reshape(-1)
    k = _stage_of(problem, x, f"; the {guess.source!r} guess has {x.size}")
    lam = guess.multipliers
    if lam is None:
        return Start(k, x, None, "cold")
    return Start(k, x, checked_multipliers(problem.stages[k].nlp, lam), "warm", predicted=True)


# -- candidates and merits --------------------------------------------------------------------------------
_PROVIDERS: dict[tuple[str, str], GuessProvider] = {}  # (name, robot fingerprint) -> provider, once per process


def registered_providers() -> list[str]:
    """The names `init=` accepts besides "random" (entry points of group `PROVIDER_GROUP`)."""
    return sorted(ep.name for ep in entry_points(group=PROVIDER_GROUP))


def named_provider(name: str, robot: RobotModel) -> GuessProvider:
    """The provider registered as `name` (see the module docstring), loaded on first use in this process."""
    key = (name, robot_fingerprint(robot))
    if key not in _PROVIDERS:
        found = [ep for ep in entry_points(group=PROVIDER_GROUP) if ep.name == name]
        if not found:
            names = [RANDOM_NAME, *registered_providers()]
            raise MolEnvError(
                f"init {name!r} is not a known start; use one of {names}, a Solution, a flat array, an InitialGuess "
                f"or a provider with guesses(problem, task) (reinstall the package with `pip install -e .` if "
                f"'learned' is missing)"
            )
        factory: Callable[[RobotModel], GuessProvider] = found[0].load()
        try:
            _PROVIDERS[key] = factory(robot)
        except GuessUnavailableError as e:  # kept: a model that cannot serve this robot is not reloaded per solve
            _PROVIDERS[key] = _Unavailable(str(e))
    provider = _PROVIDERS[key]
    if isinstance(provider, _Unavailable):
        raise GuessUnavailableError(provider.reason)
    return provider


@dataclass(frozen=True)
class _Unavailable:
    """A named provider that cannot serve a robot (its load raised `GuessUnavailableError`)."""

    reason: str

    def guesses(self, problem: Any, task: Task) -> Sequence[InitialGuess]:
        raise GuessUnavailableError(self.reason)


def is_guess_like(init: Any) -> bool:
    """Whether `solve` treats `init` as predicted starts (rather than "random", a Solution or an array)."""
    if isinstance(init, str):
        return init != RANDOM_NAME
    if isinstance(init, (InitialGuess, GuessProvider, Prediction)):
        return True
    return isinstance(init, (list, tuple)) and len(init) > 0 and all(isinstance(g, InitialGuess) for g in init)


def candidates_of(init: Any, problem: StagedProblem, task: Task) -> tuple[list[InitialGuess], str, float]:
    """(candidates, source, seconds spent predicting) for a guess-like `init`: an `InitialGuess`, a sequence
    of them, a provider, or a provider's name."""
    if isinstance(init, str):  # loaded once per process, not part of the prediction's time
        init = named_provider(init, problem.robot)
    t0 = time.perf_counter()
    if isinstance(init, InitialGuess):
        out = [init]
    elif isinstance(init, Prediction):
        out = list(init.guesses)
    elif isinstance(init, GuessProvider):
        out = list(init.guesses(problem, task))
    else:
        out = list(init)
    dt = init.predict_time_s if isinstance(init, Prediction) else time.perf_counter() - t0
    if not out or not all(isinstance(g, InitialGuess) for g in out):
        raise MolEnvError("a guess provider must return one or more InitialGuess objects")
    sources = "+".join(sorted({g.source for g in out}))
    finite = []
    for g in out:
        x = np.asarray(g.x, dtype=float).reshape(-1)
        k = _stage_of(problem, x, f"; the {g.source!r} guess has {x.size}", finite=False)
        lam = g.multipliers
        if not np.all(np.isfinite(x)) or (lam is not None and not all(np.all(np.isfinite(v)) for v in lam.values())):
            continue  # a prediction that is not finite (e.g. a model with NaN weights) is no start: dropped
        if lam is not None:
            checked_multipliers(problem.stages[k].nlp, lam)
        finite.append(g)
    if not finite:
        raise GuessUnavailableError(f"its prediction was not finite ({len(out)} candidate(s) of NaN or inf)")
    return finite, sources, dt


def predict_many(problem: StagedProblem, tasks: Sequence[Task], init: Any, strict: bool = False) -> list[Any]:
    """One init per task (checked tasks of `problem`'s structure): for a provider (or a provider's name) with
    `predictions(problem, tasks)`, its `Prediction`s from one batched call; otherwise `init` itself, for each
    (also when the batched call is unavailable for these tasks: each solve then says why, unless `strict`)."""
    try:
        provider = named_provider(init, problem.robot) if isinstance(init, str) and init != RANDOM_NAME else init
        batched = getattr(provider, "predictions", None)
        if batched is None or not tasks:
            return [init] * len(tasks)
        out = list(batched(problem, list(tasks)))
    except GuessUnavailableError:
        if strict:
            raise
        return [init] * len(tasks)
    if len(out) != len(tasks) or not all(isinstance(p, Prediction) for p in out):
        raise MolEnvError("a provider's predictions(problem, tasks) must return one Prediction per task")
    return out


def guess_merit(problem: StagedProblem, p: np.ndarray, guess: InitialGuess) -> float:
    """The guess's merit, scored like the default start on the first stage: a vector of a later stage (variant
    III's joint-limited one) is read there by block names, so that its extra variables and constraints (the
    knee/elbow axes, the joint limits) do not count against it. +inf for a vector of no stage's size."""
    x = np.asarray(guess.x, dtype=float).reshape(-1)
    first = problem.stages[0]
    for stage in problem.stages:
        if stage.nlp.variables.size != x.size or not np.all(np.isfinite(x)):
            continue
        rows = _first_stage_rows(stage.nlp, first.nlp)
        if rows is None:  # no common reading: its own stage
            return merit(stage, x, p)
        return merit(first, x[rows], p)
    return math.inf


def _first_stage_rows(nlp: PostureNLP, first: PostureNLP) -> np.ndarray | None:
    """The entries of an `nlp` vector that make the `first` stage's vector, by block names (None: the blocks do
    not match), computed once per pair of NLPs and kept on `nlp`."""
    cache = getattr(nlp, "__dict__", {}).setdefault("_first_stage_rows", {})  # {} kept nowhere: no __dict__
    if id(first) not in cache:
        src, dst = nlp.variables, first.variables
        if all(n in src and src[n].stop - src[n].start == sl.stop - sl.start for n, sl in dst.blocks.items()):
            cache[id(first)] = np.concatenate([src.rows(n) for n in dst.blocks])
        else:
            cache[id(first)] = None
    return cache[id(first)]


def choose_guess(
    problem: Any, task: Task, init: Any, seed: int | None = None
) -> tuple[InitialGuess | None, dict[str, Any]]:
    """The candidate of lowest merit among `init`'s (a guess-like init, see `candidates_of`) and
    {"source", "candidates", "selected", "predict_time_s"}: what `solve` with select="merit" would solve, for a
    caller that sends the chosen guess elsewhere (e.g. a `SolveJob` of the batch runner). With `seed`, the
    default random start of that seed is in the set: (None, info with selected "default") when it wins.
    `problem` is a `PostureProblem`."""
    task = problem.check_task(task)
    p = problem.parameters(task, checked=True)
    t0 = time.perf_counter()
    try:
        guesses, source, predict_s = candidates_of(init, problem, task)
    except GuessUnavailableError as e:  # the default start stands in, as in `solve`
        info = {"source": _source_of(init), "candidates": 0, "predict_time_s": time.perf_counter() - t0}
        return None, info | {"selected": "default", "unavailable": f"is unavailable: {e}"}
    t0 = time.perf_counter()
    merits = [guess_merit(problem, p, g) for g in guesses]
    best = int(np.argmin(merits))
    default = math.inf if seed is None else merit(problem.stages[0], random_start(problem, task, seed).x, p)
    select_s = time.perf_counter() - t0
    info = {"source": source, "candidates": len(guesses), "predict_time_s": predict_s + select_s}
    if default < merits[best]:
        return None, info | {"selected": "default"}
    return guesses[best], info | {"selected": best}
