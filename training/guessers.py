"""Guess providers (`solvers.starts.GuessProvider`) from learned data: the network and nearest neighbours.

    learned = LearnedGuesser.load("model/warmstart.pt")          # or LearnedGuesser(net)
    knn = NearestNeighbourGuesser.from_arrays(arrays, k=1)      # memory of motion
    sol = problem.solve(task=task, init=learned, seed=0)        # falls back on a random start if it fails

Both predict, for a task of a known family, the final stage of variant III (the joint-limited stage: its
vector and IPOPT's multipliers). On a problem whose stage has exactly that layout, a guess carries the
multipliers (the warm path, `primal_only=False`); for another layout with the same posture blocks (e.g. the
stage without joint limits of variant II) the vector is copied block by block and the guess is primal only.

The family of a task is `task.extra["family"]` when the sampler set it, else the family whose canonical task
has the task's structure (a family keeps its canonical task's structure); a task of no known structure is a
`MolEnvError` that says to use `init="random"`.
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from mol_env.encoding import encode_task
from mol_env.projection import project_vector
from solvers.errors import GuessUnavailableError, MolEnvError
from solvers.ipopt import nlp_layout
from solvers.nlp.layout import BlockLayout
from solvers.problem import PostureProblem
from solvers.starts import InitialGuess, Prediction
from solvers.tasks.canonical import canonical_task
from solvers.tasks.sampling import family_names
from solvers.tasks.task import Task
from training.model import WarmStartNet
from training.train import FamilyArrays

_STRUCTURES: dict[str, Any] = {}  # family -> its canonical task's structure


@contextlib.contextmanager
def _inference() -> Iterator[None]:
    """No gradients, and one torch thread for the duration (the caller's thread count is restored): the network
    is small, and on a loaded 2-core machine a batched forward pass of 10 tasks took 60-70 ms with 2 threads
    against 1.6 ms with one (a toggle costs under 1 µs)."""
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        with torch.no_grad():
            yield
    finally:
        torch.set_num_threads(n)


def _structure(family: str) -> Any:
    if not _STRUCTURES:
        _STRUCTURES.update({f: canonical_task(f).structure for f in family_names()})
    return _STRUCTURES[family]


def families_of(task: Task, known: Sequence[str]) -> list[str]:
    """The families among `known` whose heads (or memories) serve `task`, best first: the task's own family when
    it is known (`task.extra["family"]` from the sampler, or a task name "<family>" / "<family>~<ranges>" of the
    same structure, e.g. a canonical task), else every known family of the task's structure (quadruped_sym,
    quadruped_asym and stairs_walls share one: the caller lets the merit choose)."""
    fam = task.extra.get("family") if isinstance(task.extra, Mapping) else None
    if fam in known and _structure(str(fam)) == task.structure:
        return [str(fam)]
    named = task.name.split("~", 1)[0]
    if named in known and _structure(named) == task.structure:
        return [named]
    same = [f for f in family_names() if f in known and _structure(f) == task.structure]
    if not same:
        raise GuessUnavailableError(
            f"task {task.name!r} has a structure of none of the families this model knows ({sorted(known)}); "
            "solve it with init='random'"
        )
    return same


def family_of(task: Task, known: Sequence[str]) -> str:
    """The first of `families_of(task, known)`."""
    return families_of(task, known)[0]


_LAYOUTS: dict[int, tuple[Mapping[str, Any], BlockLayout]] = {}
MAX_CACHED_LAYOUTS = 256  # heads' layouts kept (a model has one per family head)


def _layout(d: Mapping[str, Any]) -> BlockLayout:
    """The `BlockLayout` of a head's layout dict, built once per dict (a head's layout never changes once loaded;
    the projection keeps its index tables on the layout, `BlockLayout.memo`, so a fresh one each call rebuilt them:
    ~0.1 ms a prediction)."""
    cached = _LAYOUTS.get(id(d))
    if cached is not None and cached[0] is d:
        return cached[1]
    out = BlockLayout()
    for name, (a, b) in sorted(d["variables"].items(), key=lambda kv: kv[1][0]):
        out.add(name, b - a)
    if len(_LAYOUTS) >= MAX_CACHED_LAYOUTS:  # models loaded again and again: forget the oldest
        del _LAYOUTS[next(iter(_LAYOUTS))]
    _LAYOUTS[id(d)] = (d, out)
    return out


@dataclass(frozen=True)
class _Target:
    """Where a family's predictions go on a problem: a stage index, and whether its layout is the predicted one."""

    stage: int
    exact: bool
    rows: np.ndarray | None  # for a block-by-block copy: the predicted entries of each of the stage's variables


def _target(problem: PostureProblem, layout: Mapping[str, Any]) -> _Target:
    for k, stage in enumerate(problem.stages):
        if nlp_layout(stage.nlp) == layout:
            return _Target(k, True, None)
    src, dst = layout["variables"], problem.stages[0].nlp.variables
    if all(name in src and src[name][1] - src[name][0] == sl.stop - sl.start for name, sl in dst.blocks.items()):
        rows = np.concatenate([np.arange(*src[name]) for name in dst.blocks])
        return _Target(0, False, rows)
    raise GuessUnavailableError(
        "this problem's stages have a layout the model does not predict (another formulation or structure); "
        "use init='random'"
    )


def _guesses(
    problem: PostureProblem,
    layout: Mapping[str, Any],
    x: np.ndarray,
    lam_g: np.ndarray | None,
    lam_x: np.ndarray | None,
    source: str,
) -> list[InitialGuess]:
    """InitialGuess objects for candidate rows x (K, n_x) (and multipliers) predicted in `layout`."""
    target = _target(problem, layout)
    x = project_vector(x, _layout(layout))
    out = []
    for k in range(x.shape[0]):
        if target.exact:
            warm = lam_g is not None and lam_x is not None
            out.append(InitialGuess(x[k], lam_g[k] if warm else None, lam_x[k] if warm else None, source))
        else:
            out.append(InitialGuess(x[k][target.rows], source=source))
    return out


class LearnedGuesser:
    """The warm-start network as a guess provider (K candidates per task; `primal_only` drops the multipliers).

    `cover`: a provider with `predictions(problem, tasks)` for the tasks of no family this network knows (the
    shipped `learned` is covered by the general network, `training.general.guesser`, so that it serves every
    contact structure); without one such a task raises `GuessUnavailableError` (the solve then runs the
    default start). Tasks of a known family never reach the cover."""

    source = "learned"

    def __init__(
        self,
        net: WarmStartNet,
        primal_only: bool = False,
        meta: Mapping[str, Any] | None = None,
        cover: Any | None = None,
    ) -> None:
        self.net, self.primal_only, self.meta, self.cover = net.eval(), primal_only, dict(meta or {}), cover

    @classmethod
    def load(cls, path: str | os.PathLike[str], primal_only: bool = False) -> LearnedGuesser:
        from training.checkpoint import load_checkpoint

        net, meta = load_checkpoint(path)
        return cls(net, primal_only, meta)

    @property
    def families(self) -> list[str]:
        return sorted(self.net.heads)

    def predict(self, task: Task) -> tuple[str, np.ndarray, np.ndarray | None, np.ndarray | None]:
        """(family, x (K, n_x), lam_g (K, n_g) or None, lam_x (K, n_x) or None) for `task`, unprojected, from the
        head of `family_of(task)`."""
        fam = family_of(task, self.families)
        return (fam, *self._predict(task, fam))

    def guesses(self, problem: PostureProblem, task: Task) -> list[InitialGuess]:
        """The K candidates of the task's family's head (of every head of its structure when its family is not
        known, `families_of`)."""
        return list(self.predictions(problem, [task])[0].guesses)

    def predictions(self, problem: PostureProblem, tasks: Sequence[Task]) -> list[Prediction]:
        """`guesses(problem, task)` of every task as `Prediction`s, from one network call per family head and
        one batched projection: for `problem.solve_batch`. Each task's `predict_time_s` is an equal share of
        the whole call. (Batched and single matrix products may differ in the last bits.)"""
        t0 = time.perf_counter()
        out: list[list[InitialGuess]] = [[] for _ in tasks]
        groups: dict[str, list[int]] = {}
        covered: list[int] = []
        for i, task in enumerate(tasks):
            try:
                fams = families_of(task, self.families)
            except GuessUnavailableError:
                if self.cover is None:
                    raise
                covered.append(i)
                fams = []
            for fam in fams:
                groups.setdefault(fam, []).append(i)
        if covered:
            for i, pred in zip(covered, self.cover.predictions(problem, [tasks[i] for i in covered]), strict=True):
                out[i] = list(pred.guesses)
        for fam, idx in groups.items():
            x, lam_g, lam_x = self._forward([tasks[i] for i in idx], fam)
            n, k = x.shape[0], x.shape[1]
            if lam_g is not None and lam_x is not None:
                lam_g, lam_x = lam_g.reshape(n * k, -1), lam_x.reshape(n * k, -1)
            rows = _guesses(problem, self.net.heads[fam].layout, x.reshape(n * k, -1), lam_g, lam_x, self.source)
            for b, i in enumerate(idx):
                out[i] += rows[b * k : (b + 1) * k]
        share = (time.perf_counter() - t0) / max(len(tasks), 1)
        return [Prediction(g, self.source, share) for g in out]

    def target_statistics(
        self, problem: PostureProblem, task: Task
    ) -> tuple[dict[str, np.ndarray | None], dict[str, np.ndarray | None]] | None:
        """(mean, std) of the training targets of `task`'s family head, each {"x", "lam_g", "lam_x"} in solver
        units (the multipliers None when `primal_only` or the network has none), or None when no stage of
        `problem` has the predicted layout (e.g. variant II): the scales of WarmStart-v0's residual and full
        actions (`mol_env.start_actions`)."""
        fam = families_of(task, self.families)[0]
        spec = self.net.heads[fam]
        if not _target(problem, spec.layout).exact:
            return None
        stats = []
        for what in ("mean", "std"):
            v = getattr(self.net, f"y_{what}__{fam}").detach().cpu().numpy().astype(float)
            lam = None if self.primal_only or not self.net.config.multipliers else v[spec.n_x :]
            stats.append(
                {
                    "x": v[: spec.n_x],
                    "lam_g": None if lam is None else lam[: spec.n_g],
                    "lam_x": None if lam is None else lam[spec.n_g :],
                }
            )
        return stats[0], stats[1]

    def _predict(self, task: Task, fam: str) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        x, lam_g, lam_x = self._forward([task], fam)
        return x[0], None if lam_g is None else lam_g[0], None if lam_x is None else lam_x[0]

    def _forward(self, tasks: Sequence[Task], fam: str) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """(x, lam_g, lam_x), each (len(tasks), K, ·) in solver units, unprojected, from `fam`'s head in one
        network call; the multipliers None when `primal_only` or the network has none."""
        enc = torch.as_tensor(np.stack([encode_task(t) for t in tasks]))
        with _inference():
            y = self.net(enc, fam)
        x, lam_g, lam_x = self.net.unpack(y, fam)
        if self.primal_only or lam_g is None or lam_x is None:
            return x, None, None
        return x, lam_g, lam_x


class NearestNeighbourGuesser:
    """Memory of motion: the stored optimum (vector and multipliers) of the `k` nearest training tasks, by
    Euclidean distance between standardised task encodings within the task's family."""

    source = "knn"

    def __init__(
        self,
        memory: Mapping[str, FamilyArrays],
        k: int = 1,
        primal_only: bool = False,
        meta: Mapping[str, Any] | None = None,
    ) -> None:
        if k < 1:
            raise MolEnvError(f"k must be >= 1, got {k}")
        if not memory or any(a.n == 0 for a in memory.values()):
            raise MolEnvError("a nearest-neighbour memory needs at least one solved task per family")
        self.memory, self.k, self.primal_only, self.meta = dict(memory), k, primal_only, dict(meta or {})
        allenc = np.concatenate([a.encoding for a in self.memory.values()]).astype(float)
        self.mean, self.std = allenc.mean(0), np.maximum(allenc.std(0), 1e-6)
        self._keys = {f: (a.encoding - self.mean) / self.std for f, a in self.memory.items()}

    @property
    def families(self) -> list[str]:
        return sorted(self.memory)

    def neighbours(self, task: Task, family: str | None = None) -> tuple[str, np.ndarray]:
        """(family, indices of the k nearest stored tasks of `family` (default `family_of(task)`), nearest
        first)."""
        fam = family or family_of(task, self.families)
        q = (encode_task(task).astype(float) - self.mean) / self.std
        d = np.linalg.norm(self._keys[fam] - q, axis=1)
        k = min(self.k, d.size)
        idx = np.argpartition(d, k - 1)[:k]
        return fam, idx[np.argsort(d[idx])]

    def guesses(self, problem: PostureProblem, task: Task) -> list[InitialGuess]:
        """The k nearest stored optima of the task's family (of every family of its structure when its family is
        not known, `families_of`)."""
        out = []
        for fam in families_of(task, self.families):
            _, idx = self.neighbours(task, fam)
            a = self.memory[fam]
            lam_g = None if self.primal_only else a.lam_g[idx]
            lam_x = None if self.primal_only else a.lam_x[idx]
            out += _guesses(problem, a.layout, a.x[idx], lam_g, lam_x, self.source)
        return out


class CombinedGuesser:
    """The candidates of several providers together (e.g. the network's and the nearest neighbour's); the solve's
    merit selection (`solvers.starts`) picks among them, with the default start in the set."""

    def __init__(self, *providers: Any, source: str | None = None) -> None:
        if not providers:
            raise MolEnvError("give at least one provider to combine")
        self.providers = providers
        self.source = source

    def guesses(self, problem: PostureProblem, task: Task) -> list[InitialGuess]:
        out = [g for p in self.providers for g in p.guesses(problem, task)]
        if self.source is None:
            return out
        return [InitialGuess(g.x, g.lam_g, g.lam_x, self.source) for g in out]
