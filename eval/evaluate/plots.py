"""Figures of an evaluation summary (`eval.evaluate`): CDFs of IPOPT iterations and time per method, and
per-family median iterations, one figure set per range setting. PNG files, written atomically."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from solvers.atomic import atomic_path


def _save(fig: Any, path: Path) -> Path:
    import matplotlib.pyplot as plt

    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=120)
    plt.close(fig)
    return path


def plot_evaluation(summary: Mapping[str, Any], folder: str | os.PathLike[str]) -> list[Path]:
    """Write `cdf_<ranges>.png` and `families_<ranges>.png` per range setting into `folder`; returns the paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for r, block in summary["ranges"].items():
        methods = list(block["methods"])
        recs = [x for x in summary["records"] if x["ranges"] == r]
        fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
        for m in methods:
            mine = [x for x in recs if x["method"] == m]
            its = np.sort([x["iterations"] for x in mine])
            tim = np.sort([1e3 * x["ipopt_time_s"] for x in mine if x["ipopt_time_s"] is not None])
            for ax, v in ((axes[0], its), (axes[1], tim)):
                ax.step(v, np.arange(1, v.size + 1) / max(v.size, 1), where="post", label=m)
        axes[0].set_xlabel("IPOPT iterations (variant III, all stages)")
        axes[1].set_xlabel("IPOPT time [ms]")
        for ax in axes:
            ax.set_xscale("symlog", linthresh=1.0)  # a 0-iteration solve (an exact kNN hit) stays on the plot
            ax.set_ylabel("share of tasks")
            ax.grid(alpha=0.3)
        axes[0].legend()
        fig.suptitle(f"{r} ranges: {block['tasks']} unseen tasks")
        fig.tight_layout()
        out.append(_save(fig, folder / f"cdf_{r}.png"))

        fams = list(next(iter(block["methods"].values()))["families"])
        fig, ax = plt.subplots(figsize=(10, 3.8))
        width = 0.8 / len(methods)
        for k, m in enumerate(methods):
            vals = [block["methods"][m]["families"][f]["median_iterations"] for f in fams]
            ax.bar(np.arange(len(fams)) + k * width, vals, width, label=m)
        ax.set_xticks(np.arange(len(fams)) + 0.4 - width / 2, fams)
        ax.set_ylabel("median IPOPT iterations")
        ax.set_title(f"{r} ranges, per family")
        ax.legend()
        ax.grid(axis="y", alpha=0.3)
        fig.tight_layout()
        out.append(_save(fig, folder / f"families_{r}.png"))
    return out
