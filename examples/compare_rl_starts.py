"""Saved RL warm-start policies against random starts, the zero action and the nominal optimum (the BC teacher).

    python examples/compare_rl_starts.py out/rl/ppo out/rl/ppo_bc --n-tasks 20 --json out/rl/compare_all.json

All methods solve the same fresh tasks per family (variant III, `training.rl.compare.compare_starts`); each policy
is labelled by its folder name.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from solvers.atomic import write_text_atomic
from training.rl.bc import NominalTeacher
from training.rl.compare import ActionGuesser, compare_starts, format_comparison
from training.rl.env import POSTURE_ACTION_SIZE
from training.rl.guesser import PolicyGuesser


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("models", nargs="+", type=Path, help="folders written by `mol-env train-rl --out`")
    ap.add_argument("--n-tasks", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--variant", default="III")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()

    guessers = {m.name: PolicyGuesser.load(m) for m in args.models}
    families = next(iter(guessers.values())).sidecar["families"]
    methods = {
        "random": "random",
        "zero": ActionGuesser(lambda task: np.zeros(POSTURE_ACTION_SIZE), "zero"),
        "nominal": ActionGuesser(NominalTeacher(families), "nominal"),
        **guessers,
    }
    summary = compare_starts(methods, families, n_tasks=args.n_tasks, seed=args.seed, variant=args.variant)
    print(format_comparison(summary))
    if args.json is not None:
        write_text_atomic(args.json, json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
