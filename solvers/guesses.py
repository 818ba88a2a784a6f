"""Predicted starts: solve from one or several initial guesses (learned, retrieved, a policy's), never worse in
success than the default random start.

    guess = InitialGuess(x, lam_g, lam_x, source="learned")      # a stage's normalised vector (+ multipliers)
    sol = problem.solve(task=task, init=[guess, other], seed=0)   # picks one by merit, falls back on random
    sol = problem.solve(task=task, init=predictor, seed=0)        # anything with `guesses(problem, task)`
    sol = problem.solve(task=task, init="learned", seed=0)        # a named provider (entry points, below)
    sol.guess                                                     # what was tried, chosen, and whether it fell back

A guess holds a flat normalised vector of one stage's layout (stage II's, or the joint-limited stage's, which
has the knee/elbow axes; for variant III the latter starts directly at the joint-limited stage, see
`PostureProblem.solve`) and optionally IPOPT's multipliers for that stage, which put the solve on the warm path.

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

Fallback: if the chosen candidate (or every candidate with "all") fails, the default start, the paper's random
start with `seed`, is solved, the result's `start` is "random_fallback", its `status` says which start failed,
and its iterations and times include the failed attempt. So a predicted start is never worse in success than
a random one, and what the failure cost is counted.

Named providers: `init="<name>"` loads the provider registered under that name in the entry-point group
`mol_env.guess_providers` (a callable robot → provider; the package registers "learned" and "knn", the shipped
models of `training`), once per process. `solvers` itself imports nothing of `training`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import TYPE_CHECKING, Any, Literal, Protocol, runtime_checkable

import numpy as np

from solvers.errors import MolEnvError
from solvers.ipopt import checked_multipliers, merit
from solvers.tasks import Task

if TYPE_CHECKING:
    from solvers.problem import PostureProblem
    from solvers.robot import RobotModel
    from solvers.solution import Solution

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


@runtime_checkable
class GuessProvider(Protocol):
    """Anything that proposes starts for a task: a learned model, a nearest-neighbour memory, a policy."""

    def guesses(self, problem: PostureProblem, task: Task) -> Sequence[InitialGuess]:
        """One or more candidate starts for `task` on `problem`'s stages, best first."""
        ...


_PROVIDERS: dict[tuple[str, str], GuessProvider] = {}  # (name, robot fingerprint) -> provider, once per process


def registered_providers() -> list[str]:
    """The names `init=` accepts besides "random" (entry points of group `PROVIDER_GROUP`)."""
    return sorted(ep.name for ep in entry_points(group=PROVIDER_GROUP))


def named_provider(name: str, robot: RobotModel) -> GuessProvider:
    """The provider registered as `name` (see the module docstring), loaded on first use in this process."""
    from solvers.robot import robot_fingerprint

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
        _PROVIDERS[key] = factory(robot)
    return _PROVIDERS[key]


def candidates_of(init: Any, problem: PostureProblem, task: Task) -> tuple[list[InitialGuess], str, float]:
    """(candidates, source, seconds spent predicting) for a guess-like `init`: an `InitialGuess`, a sequence
    of them, a provider, or a provider's name."""
    if isinstance(init, str):  # loaded once per process, not part of the prediction's time
        init = named_provider(init, problem.robot)
    t0 = time.perf_counter()
    if isinstance(init, InitialGuess):
        out = [init]
    elif isinstance(init, GuessProvider):
        out = list(init.guesses(problem, task))
    else:
        out = list(init)
    dt = time.perf_counter() - t0
    if not out or not all(isinstance(g, InitialGuess) for g in out):
        raise MolEnvError("a guess provider must return one or more InitialGuess objects")
    sizes = [st.nlp.n_variables for st in problem.stages]
    sources = sorted({g.source for g in out})
    finite = []
    for g in out:
        x = np.asarray(g.x, dtype=float).reshape(-1)
        if x.size not in sizes:
            raise MolEnvError(
                f"an initial vector must hold the variables of a stage ({' or '.join(map(str, sizes))} numbers); "
                f"the {g.source!r} guess has {x.size}"
            )
        if not np.all(np.isfinite(x)) or (g.multipliers is not None and not _finite_multipliers(g)):
            continue  # a prediction that is not finite (a model with NaN weights) is no start: dropped
        if g.multipliers is not None:
            checked_multipliers(problem.stages[sizes.index(x.size)].nlp, g.multipliers)
        finite.append(g)
    return finite, "+".join(sources), dt


def _finite_multipliers(guess: InitialGuess) -> bool:
    return all(np.all(np.isfinite(m)) for m in (guess.multipliers or {}).values())


def is_guess_like(init: Any) -> bool:
    """Whether `solve` treats `init` as predicted starts (rather than "random", a Solution or an array)."""
    if isinstance(init, str):
        return init != RANDOM_NAME
    if isinstance(init, (InitialGuess, GuessProvider)):
        return True
    return isinstance(init, (list, tuple)) and len(init) > 0 and all(isinstance(g, InitialGuess) for g in init)


def solve_from_guesses(
    problem: PostureProblem,
    task: Task,
    init: Any,
    seed: int | None,
    select: Select = "merit",
    fallback: bool = True,
) -> Solution:
    """`problem.solve` for guess-like starts (module docstring); `task` is already checked."""
    if select not in ("merit", "all"):
        raise MolEnvError(f"select must be 'merit' or 'all', got {select!r}")
    guesses, source, predict_s = candidates_of(init, problem, task)
    if not guesses:  # every candidate was not finite: the default start, as after a failed learned start
        if seed is None:
            seed = int(np.random.SeedSequence().generate_state(1)[0] >> 1)
        rnd = problem.solve(task=task, init=RANDOM_NAME, seed=seed)
        info = {"source": source, "candidates": 0, "selected": "default", "tried": [], "merits": [],
                "default_merit": None, "select": select, "predict_time_s": predict_s, "fallback": True}  # fmt: skip
        status = f"{rnd.status} (random fallback: the {source} start was not finite)"
        return _with(rnd, info, _cost([rnd]), status, "random_fallback")
    t0 = time.perf_counter()
    merits = [guess_merit(problem, task, g) for g in guesses]
    order = sorted(range(len(guesses)), key=lambda i: merits[i])
    tried = order[:1] if select == "merit" else order
    if seed is None:  # one draw for both the default's merit and its solve
        seed = int(np.random.SeedSequence().generate_state(1)[0] >> 1)
    default = default_merit(problem, task, seed) if fallback else math.inf
    predict_s += time.perf_counter() - t0  # the prediction and its merit selection, as `choose_guess` counts
    if select == "merit" and default < merits[order[0]]:  # the default start looks better: solve it instead
        rnd = problem.solve(task=task, init=RANDOM_NAME, seed=seed)
        info = {"source": source, "candidates": len(guesses), "selected": "default", "tried": [],
                "merits": [float(m) for m in merits], "default_merit": default, "select": select,
                "predict_time_s": predict_s, "fallback": False}  # fmt: skip
        return _with(rnd, info, _cost([rnd]), rnd.status, rnd.start)
    sols = [problem.solve(task=task, init=guesses[i].x, init_multipliers=guesses[i].multipliers) for i in tried]
    ok = [k for k, s in enumerate(sols) if s.success]
    best = min(ok, key=lambda k: sols[k].objective) if ok else 0
    info: dict[str, Any] = {
        "source": source,
        "candidates": len(guesses),
        "selected": tried[best],
        "tried": [int(i) for i in tried],
        "merits": [float(m) for m in merits],
        "default_merit": default if math.isfinite(default) else None,
        "select": select,
        "predict_time_s": predict_s,
        "fallback": False,
    }
    cost = _cost(sols)
    if ok or not fallback:
        return _with(sols[best], info, cost, sols[best].status, sols[best].start)
    rnd = problem.solve(task=task, init=RANDOM_NAME, seed=seed)
    info |= {"fallback": True, "attempt": cost | {"status": sols[best].status}}
    status = f"{rnd.status} (random fallback: the {source} start ended with {sols[best].status})"
    return _with(rnd, info, _cost([*sols, rnd]), status, "random_fallback")


def choose_guess(
    problem: PostureProblem, task: Task, init: Any, seed: int | None = None
) -> tuple[InitialGuess | None, dict[str, Any]]:
    """The candidate of lowest merit among `init`'s (a guess-like init, see `candidates_of`) and
    {"source", "candidates", "selected", "predict_time_s"}: what `solve` with select="merit" would solve, for a
    caller that sends the chosen guess elsewhere (e.g. a `SolveJob` of the batch runner). With `seed`, the
    default random start of that seed is in the set: (None, info with selected "default") when it wins."""
    task = problem.check_task(task)
    guesses, source, predict_s = candidates_of(init, problem, task)
    if not guesses:  # no finite candidate: the default start
        return None, {"source": source, "candidates": 0, "predict_time_s": predict_s, "selected": "default"}
    t0 = time.perf_counter()
    merits = [guess_merit(problem, task, g) for g in guesses]
    best = int(np.argmin(merits))
    default = math.inf if seed is None else default_merit(problem, task, seed)  # no seed: no default in the set
    select_s = time.perf_counter() - t0
    info = {"source": source, "candidates": len(guesses), "predict_time_s": predict_s + select_s}
    if default < merits[best]:
        return None, info | {"selected": "default"}
    return guesses[best], info | {"selected": best}


def default_merit(problem: PostureProblem, task: Task, seed: int | None) -> float:
    """The merit of the default start: the paper's random start of `seed` (the fallback)."""
    x0 = problem.random_start(task, seed, checked=True)
    return merit(problem.stages[0], x0, problem.parameters(task, checked=True))


def guess_merit(problem: PostureProblem, task: Task, guess: InitialGuess) -> float:
    """The guess's merit, scored like the default start on the first stage: a vector of a later stage (variant
    III's joint-limited one) is read there by block names, so that its extra variables and constraints (the
    knee/elbow axes, the joint limits) do not count against it. +inf for a vector of no stage's size."""
    x = np.asarray(guess.x, dtype=float).reshape(-1)
    first = problem.stages[0].nlp.variables
    for stage in problem.stages:
        src = stage.nlp.variables
        if src.size != x.size or not np.all(np.isfinite(x)):
            continue
        if src.blocks != first.blocks and all(
            n in src and src[n].stop - src[n].start == sl.stop - sl.start for n, sl in first.blocks.items()
        ):
            x = np.concatenate([x[src[n]] for n in first.blocks])
        elif src.blocks != first.blocks:  # no common reading: its own stage
            return merit(stage, x, problem.parameters(task, checked=True))
        return merit(problem.stages[0], x, problem.parameters(task, checked=True))
    return math.inf


def _cost(sols: Sequence[Solution]) -> dict[str, Any]:
    ipopt = [st.get("ipopt_time_s", math.nan) for s in sols for st in s.stages]
    total = float(sum(ipopt)) if ipopt else math.nan
    return {
        "iterations": int(sum(s.iterations for s in sols)),
        "solve_time_s": float(sum(s.solve_time_s for s in sols)),
        "ipopt_time_s": total if math.isfinite(total) else None,
    }


def _with(sol: Solution, info: dict[str, Any], cost: dict[str, Any], status: str, start: str) -> Solution:
    from dataclasses import replace

    info = info | {"total": cost}
    return replace(
        sol, guess=info, status=status, start=start, iterations=cost["iterations"], solve_time_s=cost["solve_time_s"]
    )
