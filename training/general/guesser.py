"""The general network as a guess provider for every contact structure (`init="general"`).

    provider = GeneralGuesser.load("model/general/general.pt", coman())   # a folder of `mol-env general train`
    sol = problem.solve(task=task, init=provider, seed=0)
    sol = problem.solve(task=task, init="general", seed=0)   # the shipped one (`training.pretrained.general_provider`)

For a task of any structure: its family-free encoding → one network call → the limbwise solution in the task
frame → back to the world frame at the task's reference point → mapped into the problem's last stage layout
(variant III: the joint-limited stage; entries the network never trained on get the representation's defaults,
`training.general.limbwise`) → projected (`mol_env.projection`). The guess carries the multipliers (the warm
path) unless `primal_only`. It cannot serve a formulation whose variables are not the limbwise blocks (the joint
model: `GuessUnavailableError`) nor a robot it was not trained for (its load raises `CheckpointMismatchError`);
the solve then runs the default start and says why.
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from mol_env.projection import project_vector
from solvers.robots.model import RobotModel
from solvers.starts import InitialGuess, Prediction
from solvers.tasks.task import Task
from training.general.encoding import general_encoding, reference_n
from training.general.limbwise import Limbwise, from_limbwise, from_task_frame
from training.general.model import GeneralNet, load_general_checkpoint
from training.guessers import _inference

GENERAL_FILE = "general.pt"
GENERAL_DIR = "general"  # inside training/pretrained: the shipped model


class GeneralGuesser:
    """See the module docstring."""

    source = "general"

    def __init__(self, net: GeneralNet, primal_only: bool = False, meta: Mapping[str, Any] | None = None) -> None:
        self.net, self.primal_only, self.meta = net.eval(), primal_only, dict(meta or {})

    @classmethod
    def load(
        cls, path: str | os.PathLike[str], robot: RobotModel | None = None, primal_only: bool = False
    ) -> GeneralGuesser:
        net, meta = load_general_checkpoint(path, robot)
        return cls(net, primal_only, meta)

    def limbwise(self, tasks: Sequence[Task]) -> Limbwise:
        """The network's limbwise solutions of `tasks` (world frame); masks: the entries it was trained on."""
        enc = np.stack([general_encoding(t) for t in tasks])
        with _inference():
            x, lam_x, lam_g, tx, tg = self.net.predict(enc)
        n = len(tasks)
        lw = Limbwise(x, lam_x, lam_g, np.broadcast_to(tx, x.shape), np.broadcast_to(tg, lam_g.shape))
        return from_task_frame(lw, np.stack([reference_n(t) for t in tasks]).reshape(n, 3))

    def guesses(self, problem: Any, task: Task) -> list[InitialGuess]:
        return list(self.predictions(problem, [task])[0].guesses)

    def predictions(self, problem: Any, tasks: Sequence[Task]) -> list[Prediction]:
        """One candidate per task, from one network call; each task's `predict_time_s` is an equal share."""
        t0 = time.perf_counter()
        nlp = problem.stages[-1].nlp
        x, lam_g, lam_x = from_limbwise(nlp, self.limbwise(tasks))
        x = project_vector(x, nlp.variables)
        out = []
        for k in range(len(tasks)):
            g = InitialGuess(x[k], source=self.source)
            if not self.primal_only:
                g = InitialGuess(x[k], lam_g[k], lam_x[k], self.source)
            out.append(g)
        share = (time.perf_counter() - t0) / max(len(tasks), 1)
        return [Prediction([g], self.source, share) for g in out]


class LimbwiseNearestGuesser:
    """The kNN baseline in the same representation: the stored optimum (limbwise, task frame) of the nearest
    training task of any structure, by Euclidean distance between standardised general encodings, moved to the
    query's reference point and mapped into the problem's layout (entries the neighbour lacks: defaults)."""

    source = "knn_general"

    def __init__(self, data: Any, primal_only: bool = False) -> None:
        from training.general.train import training_rows

        enc, targets, masks = training_rows(data)
        self.mean, self.std = enc.mean(0), np.maximum(enc.std(0), 1e-6)
        self.keys = (enc - self.mean) / self.std
        self.targets, self.masks, self.primal_only = targets, masks.astype(bool), primal_only

    def guesses(self, problem: Any, task: Task) -> list[InitialGuess]:
        from training.general.limbwise import UNIVERSAL

        q = (general_encoding(task) - self.mean) / self.std
        i = int(np.argmin(np.einsum("ij,ij->i", self.keys - q, self.keys - q)))
        nx, t, m = UNIVERSAL.n_x, self.targets[i][None], self.masks[i][None]
        lw = Limbwise(t[:, :nx], t[:, nx : 2 * nx], t[:, 2 * nx :], m[:, :nx], m[:, 2 * nx :])
        nlp = problem.stages[-1].nlp
        x, lam_g, lam_x = from_limbwise(nlp, from_task_frame(lw, reference_n(task)[None]))
        x = project_vector(x, nlp.variables)
        if self.primal_only:
            return [InitialGuess(x[0], source=self.source)]
        return [InitialGuess(x[0], lam_g[0], lam_x[0], self.source)]
