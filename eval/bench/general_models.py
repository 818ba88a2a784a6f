"""Several general models on the same unseen tasks, in ONE run: the screen of a training recipe against the
shipped model (iterations are deterministic for a model and a task; wall times are compared only within a run,
the methods interleaved task by task).

    python -m eval.bench.general_models --model shipped=training/pretrained/general --model new=out/models/new \\
        --n-general 200 --json out/models.json
    python -m eval.bench.general_models --model shipped=training/pretrained/general \\
        --model pair=out/models/a+out/models/b      # an ensemble: the members' limbwise predictions averaged

Every method runs through `eval.evaluate.general.evaluate_general` (the public `problem.solve(task, init=...)`
call, random starts included as the baseline; `--reference-starts` more random starts for the best known). Besides
its tables, per model and split against the first `--model`: the tasks with fewer / more iterations, the mean
and the sum of the iterations, and the paired bootstrap interval of the first model's median over this one's.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from eval.evaluate.general import evaluate_general, format_general, speedup_interval


class AveragedNets:
    """The members' `predict` averaged entry by entry (their standardisations may differ: each member's output is
    averaged in solver units); trained where any member is."""

    def __init__(self, nets: Sequence[Any]) -> None:
        self.nets = list(nets)

    def eval(self) -> AveragedNets:
        return self

    def predict(self, encodings: np.ndarray) -> tuple[np.ndarray, ...]:
        outs = [n.predict(encodings) for n in self.nets]
        x, lam_x, lam_g = (np.mean([o[k] for o in outs], axis=0) for k in range(3))
        tx, tg = (np.any([o[k] for o in outs], axis=0) for k in (3, 4))
        return x, lam_x, lam_g, tx, tg


def provider(spec: str) -> Any:
    """A general provider of `spec`: a model folder, or folders joined by '+' (their average)."""
    from training.general.guesser import GENERAL_FILE, GeneralGuesser
    from training.general.model import load_general_checkpoint

    nets = [load_general_checkpoint(Path(f) / GENERAL_FILE)[0] for f in spec.split("+")]
    return GeneralGuesser(nets[0] if len(nets) == 1 else AveragedNets(nets))  # type: ignore[arg-type]


def paired(records: Sequence[dict[str, Any]], method: str, base: str) -> dict[str, Any]:
    """`method` against `base` on the tasks both ran: fewer / equal / more iterations, means and sums."""
    per: dict[str, dict[int, int]] = {method: {}, base: {}}
    for r in records:
        if r["method"] in per:
            per[r["method"]][r["task"]] = int(r["iterations"])
    tasks = sorted(set(per[method]) & set(per[base]))
    a = np.array([per[method][t] for t in tasks])
    b = np.array([per[base][t] for t in tasks])
    return {
        "fewer": int((a < b).sum()),
        "equal": int((a == b).sum()),
        "more": int((a > b).sum()),
        "mean": float(a.mean()),
        "base_mean": float(b.mean()),
        "median": float(np.median(a)),
        "base_median": float(np.median(b)),
        "base_over_method_ci95": speedup_interval(records, method, base=base),
    }


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", action="append", required=True, help="name=folder or name=folder+folder (average)")
    ap.add_argument("--split", action="append", default=None, help="general_train, general_held_out (default both)")
    ap.add_argument("--n-general", type=int, default=200)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--reference-starts", type=int, default=0)
    ap.add_argument("--no-random", action="store_true", help="leave the random baseline out")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    specs = dict(m.split("=", 1) for m in args.model)
    methods: dict[str, Any] = {} if args.no_random else {"random": None}
    methods |= {name: provider(spec) for name, spec in specs.items()}
    splits = args.split or ["general_train", "general_held_out"]
    summary = evaluate_general(
        methods, 1, args.seed, splits, reference_starts=args.reference_starts, workers=1, n_general=args.n_general
    )
    print(format_general(summary))
    first = next(iter(specs))
    summary["paired"] = {}
    for split in splits:
        recs = [r for r in summary["records"] if r["split"] == split]
        for name in list(specs)[1:]:
            p = paired(recs, name, first)
            summary["paired"][f"{split}/{name}"] = p
            lo, hi = p["base_over_method_ci95"]
            print(
                f"{split} {name} vs {first}: median {p['median']:.1f} vs {p['base_median']:.1f}, mean "
                f"{p['mean']:.2f} vs {p['base_mean']:.2f}, fewer/equal/more {p['fewer']}/{p['equal']}/{p['more']}, "
                f"{first}/{name} median [95 %] {lo:.2f}–{hi:.2f}"
            )
    summary["models"] = specs
    if args.json:
        from solvers.atomic import write_text_atomic

        write_text_atomic(args.json, json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
