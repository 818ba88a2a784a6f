"""What `training.dataset.generate_dataset` reports (`DatasetSummary`) and the per-family table of
`mol-env data generate` and `mol-env data info` (`format_stats`)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any


@dataclass
class DatasetSummary:
    """What `generate_dataset` did. Times [s], sizes [bytes]."""

    out_dir: str
    config: dict[str, Any]
    families: dict[str, dict[str, Any]]  # FamilyData.stats() per family
    n_solves: int
    chunks_total: int
    chunks_solved: int  # in this call (the others were found finished in runs/)
    wall_time_s: float  # of this call
    solve_time_s: float  # summed over every start, all calls (solver wall time)
    runs_bytes: int  # size of runs/ when the shards were written
    runs_kept: bool
    already_complete: bool  # the folder held this finished dataset; nothing was solved

    def to_dict(self) -> dict[str, Any]:
        return {"schema": "mol_env.dataset_summary/1", **asdict(self)}

    def format(self) -> str:
        c = self.config
        general = c["families"] == ["general"]  # training.general_dataset: blocks of tasks of every structure
        head = (
            f"general dataset {self.out_dir}: {c['n_tasks']} tasks × {c['starts']} starts (variant {c['variant']}, "
            f"split {c['ranges']}, seed {c['seed']}, blocks of {c.get('block_tasks')})"
            if general
            else f"dataset {self.out_dir}: {len(c['families'])} families × {c['n_tasks']} tasks × {c['starts']} starts "
            f"(variant {c['variant']}, ranges {c['ranges']}, seed {c['seed']})"
        )
        unit = "blocks" if general else "chunks"
        if self.already_complete:
            tail = "already complete: nothing solved"
        else:
            runs = "kept" if self.runs_kept else "deleted"
            tail = (
                f"wall time {self.wall_time_s:.1f} s ({self.chunks_solved} of {self.chunks_total} {unit} solved now), "
                f"solver time {self.solve_time_s:.1f} s, runs/ {self.runs_bytes / 1e6:.1f} MB {runs}"
            )
        return "\n".join([head, format_stats(self.families, "structure" if general else "family"), tail])


def format_stats(stats: dict[str, dict[str, Any]], label: str = "family") -> str:
    """A table of `FamilyData.stats()` per family (or per structure: `label`)."""

    def f(v: float | None, fmt: str) -> str:
        return "-" if v is None or not math.isfinite(v) else format(v, fmt)

    head = f"{label:16s} {'tasks':>5s} {'solved':>7s} {'starts ok':>9s} {'at best':>7s} {'med it':>6s} {'med ms':>7s}"
    rows = [head, "-" * len(head)]
    for fam, s in stats.items():
        t = s["median_start_ipopt_time_s"]
        rows.append(
            f"{fam:16s} {s['n_tasks']:5d} {f(s['success_rate'], '7.1%')} {f(s['start_success_rate'], '9.1%')} "
            f"{f(s['mean_at_best'], '7.1%')} {f(s['median_start_iterations'], '6.0f')} "
            f"{f(None if t is None else 1e3 * t, '7.1f')}"
        )
    return "\n".join(rows)
