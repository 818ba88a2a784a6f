"""The shipped warm-start models for the default robot, and the named guess providers of `solvers.starts`.

    PostureProblem(...).solve(init="learned")      # the shipped network (entry point "learned"; the general
                                                   # network for structures of no family)
    PostureProblem(...).solve(init="knn")          # the shipped nearest-neighbour memory (entry point "knn")
    PostureProblem(...).solve(init="rl")           # the shipped SB3 policy (entry point "rl")
    PostureProblem(...).solve(init="general")      # the shipped general network alone (entry point "general")
    learned_provider(coman(), model_dir="model/")  # a model folder written by `mol-env train`

A model folder holds `warmstart.pt` (`training.checkpoint`), `knn.npz` (`training.memory`), `train.json`
(how it was trained) and optionally `rl/` (`mol-env train-rl`) and `general/` (`mol-env general train`). The
shipped one is `training/pretrained/`, reproduced by `make train` (with `general/`; `make train-rl` for `rl/`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from solvers.robots.model import RobotModel
from training.errors import CheckpointError
from training.guessers import LearnedGuesser, NearestNeighbourGuesser
from training.memory import read_memory

PRETRAINED_DIR = Path(__file__).with_name("pretrained")
NETWORK_FILE, MEMORY_FILE, TRAIN_FILE = "warmstart.pt", "knn.npz", "train.json"
RL_DIR = "rl"  # the SB3 policy of `mol-env train-rl` (policy.zip, policy.json), inside a model folder


def default_model_dir(robot: RobotModel | None = None) -> Path:
    """The shipped model folder of `robot`: `training/pretrained/<robot name>/` when one is shipped for a robot
    other than coman (e.g. `pretrained/g1/`), else `training/pretrained/` (coman's; another robot's problem is
    then refused by the fingerprint check, `CheckpointMismatchError`)."""
    if robot is not None and robot.name != "coman" and (PRETRAINED_DIR / robot.name / NETWORK_FILE).is_file():
        return PRETRAINED_DIR / robot.name
    return PRETRAINED_DIR


def _file(model_dir: str | os.PathLike[str] | None, name: str, robot: RobotModel | None = None) -> Path:
    folder = default_model_dir(robot) if model_dir is None else Path(model_dir)
    path = folder / name
    if not path.is_file():
        if name.startswith(f"{RL_DIR}/"):
            hint = (
                "`make train-rl` rebuilds the shipped policy"
                if model_dir is None
                else f"`mol-env train-rl --out {folder / RL_DIR}` writes it"
            )
        else:
            hint = (
                "`make train` rebuilds the shipped model"
                if model_dir is None
                else "`mol-env train --out DIR` writes it"
            )
        raise CheckpointError(f"{path} is missing; {hint}")
    return path


def learned_provider(
    robot: RobotModel | None = None,
    model_dir: str | os.PathLike[str] | None = None,
    primal_only: bool = False,
    general: bool = True,
) -> LearnedGuesser:
    """The network of `model_dir` (default: the shipped one of `robot`, `default_model_dir`) as a guess provider.
    With `general`, a general model in `model_dir/general/` (`mol-env general train`; the shipped one is there)
    serves the tasks of every structure no family has (`LearnedGuesser.cover`); a folder without one, or one
    trained for another robot, leaves those tasks to the default start."""
    from training.checkpoint import load_checkpoint

    net, meta = load_checkpoint(_file(model_dir, NETWORK_FILE, robot), robot)
    return LearnedGuesser(net, primal_only, meta, _general_cover(robot, model_dir, primal_only) if general else None)


def _general_cover(robot: RobotModel | None, model_dir: str | os.PathLike[str] | None, primal_only: bool) -> Any:
    """The general network of `model_dir/general/` for `robot`, or None when there is none for it."""
    from training.errors import CheckpointMismatchError
    from training.general.guesser import GENERAL_DIR, GENERAL_FILE

    folder = (default_model_dir(robot) if model_dir is None else Path(model_dir)) / GENERAL_DIR
    if not (folder / GENERAL_FILE).is_file():
        return None
    try:
        return general_provider(robot, folder, primal_only)
    except CheckpointMismatchError:  # a general model of another robot: the family heads alone
        return None


def general_provider(
    robot: RobotModel | None = None, model_dir: str | os.PathLike[str] | None = None, primal_only: bool = False
) -> Any:
    """The general network (`training.general.guesser.GeneralGuesser`) of `model_dir` (default: the shipped one,
    training/pretrained/general/general.pt) as a guess provider: one network for every contact structure."""
    from training.general.guesser import GENERAL_DIR, GENERAL_FILE, GeneralGuesser

    folder = PRETRAINED_DIR / GENERAL_DIR if model_dir is None else Path(model_dir)
    return GeneralGuesser.load(_file(folder, GENERAL_FILE), robot, primal_only)


def knn_provider(
    robot: RobotModel | None = None,
    model_dir: str | os.PathLike[str] | None = None,
    k: int = 1,
    primal_only: bool = False,
) -> NearestNeighbourGuesser:
    """The nearest-neighbour memory of `model_dir` (default: the shipped one of `robot`) as a guess provider."""
    memory, meta = read_memory(_file(model_dir, MEMORY_FILE, robot), robot)
    return NearestNeighbourGuesser(memory, k=k, primal_only=primal_only, meta=meta)


def rl_provider(robot: RobotModel | None = None, model_dir: str | os.PathLike[str] | None = None) -> Any:
    """The SB3 warm-start policy in `model_dir/rl` (default: the shipped one) as a guess provider."""
    from training.rl.guesser import PolicyGuesser  # here, not at the top: it loads stable-baselines3 (~1 s)

    _file(model_dir, f"{RL_DIR}/policy.zip")
    return PolicyGuesser.load((PRETRAINED_DIR if model_dir is None else Path(model_dir)) / RL_DIR, robot)
