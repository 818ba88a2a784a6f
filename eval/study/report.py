"""The study report: Markdown, tables (the paper vs this project, per claim) and figures, from saved study JSONs.

    paths = build_report("out/results", "report", workers=2)   # report/report.md, report/fig5_convergence.png, …

Inputs (`load_results`): the JSON files in the results folder, recognised by their "schema" (any file names):

* convergence (`mol-env study convergence --json`), perturbation (`mol-env study perturbation --json`),
  objective (`mol-env study objective --json`) and sizes (`mol-env study sizes --json`): all required; a missing
  one is a `StudyInputError` naming the command that writes it;
* hold (`eval.study.hold`, `mol-env study hold --json`): optional; without it the report runs the PyBullet hold
  test of the convergence study's best variant-III optima and writes `hold.json` next to the report.

Outputs, in the output folder, each written atomically: `report.md`, `hold.json`, and the PNGs `fig5_convergence`,
`fig6_perturbation` and `fig7_objective` (`eval.study.figures`: a few trials solved again from the studies'
settings, which are deterministic).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from eval.study import report_md as md
from eval.study.convergence import STUDY_SCHEMA
from eval.study.figures import fig5, fig6, fig7, fig7_jobs, posture_metrics, solutions_of
from eval.study.hold import HOLD_SCHEMA, hold_study
from eval.study.objective import OBJECTIVE_SCHEMA
from eval.study.perturbation import PERTURBATION_SCHEMA
from eval.study.sizes import SIZES_SCHEMA
from solvers.atomic import check_output_path, write_text_atomic
from solvers.errors import StudyInputError
from solvers.jsonio import read_json

INPUTS: dict[str, tuple[str, str]] = {  # kind: (schema, the command that writes it)
    "convergence": (STUDY_SCHEMA, "mol-env study convergence --json {dir}/convergence.json"),
    "perturbation": (PERTURBATION_SCHEMA, "mol-env study perturbation --json {dir}/perturbation.json"),
    "objective": (OBJECTIVE_SCHEMA, "mol-env study objective --json {dir}/objective.json"),
    "sizes": (SIZES_SCHEMA, "mol-env study sizes --json {dir}/sizes.json"),
    "hold": (HOLD_SCHEMA, "mol-env study hold --convergence {dir}/convergence.json --json {dir}/hold.json"),
}
OPTIONAL = ("hold",)
FIGURES = {"fig5": "fig5_convergence.png", "fig6": "fig6_perturbation.png", "fig7": "fig7_objective.png"}

TORQUES_NOTE = """\
The paper's joint-space model has the 16 joint-axis torques τ ∈ R^16 as variables, with h(q) = τ + Σ Jᵀ F
(eq. 13) and |τ|² in its objective (eq. 9). This project's joint model keeps the vector model's 8 Cartesian joint
moments t1, t2 ∈ R^3 instead, with the same moment balances of the distal bodies and the same Σ|t|² objective
(`solvers/joint/nlp.py`). It is a deliberate choice, not an omission of the study:

* the two models then have the same physics and the same objective, so that they share their optima (the
  convergence study checks this: the same best objective per task and variant) and a difference in uniqueness
  or time is the parameterisation's, not the objective's. With τ ∈ R^16, the joint model would minimise only the
  actuated components and leave the bearings' components free: another optimum than the vector model's, and
  the comparison would mix two effects;
* the cost is Table I: 24 moment variables and 24 balances instead of 16 torques and 16 rows of eq. 13, so
  +8 / +8 over the paper's 50 / 58 (without torques the sizes are the paper's, 34 / 42);
* τ is still available from every solution: the PyBullet verifier projects t1, t2 on the joint axes to get its
  feed-forward.
"""


def load_results(folder: str | os.PathLike[str]) -> dict[str, dict[str, Any]]:
    """{kind: summary} of the study JSONs in `folder` (see the module docstring).

    Raises:
        StudyInputError: `folder` is not a folder, two files of one kind, or a required kind is missing (the
            message names the command that writes each missing one).
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise StudyInputError(f"--results {folder} is not a folder of study JSONs")
    kinds = {schema: kind for kind, (schema, _) in INPUTS.items()}
    found: dict[str, dict[str, Any]] = {}
    paths: dict[str, Path] = {}
    for path in sorted(folder.glob("*.json")):
        data = read_json(path, "study result", StudyInputError)
        kind = kinds.get(data.get("schema")) if isinstance(data, dict) else None
        if kind is None:
            continue
        if kind in found:
            raise StudyInputError(f"{folder} holds two {kind} results, {paths[kind].name} and {path.name}; keep one")
        found[kind], paths[kind] = data, path
    missing = [k for k in INPUTS if k not in found and k not in OPTIONAL]
    if missing:
        how = "; ".join(f"{k}: {INPUTS[k][1].format(dir=folder)}" for k in missing)
        raise StudyInputError(f"{folder} has no {', '.join(missing)} results. Write them with: {how}")
    return found


def build_report(
    results: str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    workers: int | None = None,
    backend: str = "process",
    progress: bool = False,
) -> dict[str, Path]:
    """Write the report (see the module docstring) into the folder `out`; return {name: path} of its files."""
    inputs = load_results(results)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise StudyInputError(f"--out {out} is a file; give a folder for the report")
    check_output_path(out / "report.md", "--out")
    run = {"workers": workers, "backend": backend}
    conv, pert, obj = inputs["convergence"], inputs["perturbation"], inputs["objective"]
    written: dict[str, Path] = {}
    hold = inputs.get("hold")
    if hold is None:
        hold = hold_study(conv, "III", progress=progress, **run)  # type: ignore[arg-type]
    written["hold"] = out / "hold.json"
    write_text_atomic(written["hold"], json.dumps(hold, indent=2))
    written["fig5"] = fig5(conv, out / FIGURES["fig5"], **run)
    written["fig6"] = fig6(pert, out / FIGURES["fig6"], **run)
    v7 = "III" if "III" in obj["settings"]["variants"] else obj["settings"]["variants"][0]  # joint ranges
    solutions = solutions_of(fig7_jobs(obj, v7), **run)  # type: ignore[arg-type]
    written["fig7"] = fig7(obj, out / FIGURES["fig7"], v7, solutions)
    metrics: dict[str, dict[str, dict[str, float]]] = {}
    for jid, sol in solutions.items():
        c, v, t, _ = str(jid).split("/")
        metrics.setdefault(f"{c}/{v}", {})[t] = posture_metrics(sol)
    written["report"] = out / "report.md"
    write_text_atomic(written["report"], markdown(inputs, hold, metrics))
    return written


def _settings_line(kind: str, s: dict[str, Any]) -> str:
    parts = [f"{s.get('trials')} trials per {'configuration' if kind == 'objective' else 'model'}, variant and task"]
    for key in ("models", "configs", "variants"):
        if key in s:
            parts.append(f"{key} {', '.join(s[key])}")
    if kind == "perturbation":
        parts.append(f"nominal start: seed {s['nominal_seed']}, scale {s['scale']}")
    if s.get("wall_time_s") is not None:
        workers = "all cores" if s.get("workers") is None else f"{s['workers']} workers"
        parts.append(f"wall time {s['wall_time_s'] / 60:.1f} min ({workers})")
    if s.get("load_average"):
        parts.append("machine load (1-min average) {:.1f} before, {:.1f} after".format(*s["load_average"]))
    if s.get("from_chunks"):
        parts.append(f"summarised from the run folder {s['from_chunks']}")
    return f"* **{kind}**: " + "; ".join(parts)


def markdown(inputs: dict[str, dict[str, Any]], hold: dict[str, Any], metrics: dict[str, Any]) -> str:
    """The report's Markdown text from the loaded inputs, the hold results and the Fig. 7 posture metrics."""
    conv, pert, obj, sizes = (inputs[k] for k in ("convergence", "perturbation", "objective", "sizes"))
    v7 = next(iter(metrics), "A/III").split("/")[1]
    parts = [
        "# The paper's studies, reproduced (generated by `mol-env study report`)",
        "Faraji & Ijspeert, RA-L 2017: the vector-based model against the joint-space model. The paper used SNOPT; "
        "this project uses IPOPT (CasADi, MUMPS) with the same options for both models. Times are IPOPT's own "
        "wall time (`t_wall_total`, summed over the stages of variant III). The machine (2 cores) is shared with "
        "other jobs, so absolute times compare only within one run; each run interleaves its models or "
        "configurations job by job, so that its ratios are fair.",
        "Inputs:\n\n"
        + "\n".join(_settings_line(k, inputs[k]["settings"]) for k in ("convergence", "perturbation", "objective")),
        "## The claims, paper vs here",
        md.claims(conv, pert, obj, sizes, hold),
        "Unique: the paper's criterion, the largest standard deviation over the final postures < 1e-3, here on the "
        "SI joint positions [m] of the successful starts. Best rate: the share of starts that reach the best "
        "objective found for the task and variant (by either model; for Fig. 7 by that configuration), within 1e-5.",
        "## Convergence from random starts (Fig. 5)",
        md.convergence(conv),
        "v / j: vector / joint. Optima: distinct objective values (1e-5 apart) among the successful starts.",
        f"![Fig. 5]({FIGURES['fig5']})",
        "## Perturbations of one nominal start (Fig. 6)",
        f"Nominal start: {pert['settings']['nominal']}. Trial k: {pert['settings']['perturbation']}.",
        md.perturbation(pert, conv),
        "Lowest − convergence best: this study's lowest objective minus the best the convergence study found.",
        f"![Fig. 6]({FIGURES['fig6']})",
        "## Objective configurations (Fig. 7), vector model",
        md.configs(obj),
        md.objective(obj, metrics),
        f"Base z: the base height of the configuration's lowest optimum. τ RMS and force spread (max − min over "
        f"mean of the contact forces) of that optimum, solved again, variant {v7} only.",
        f"![Fig. 7]({FIGURES['fig7']})",
        "## Problem sizes (Table I)",
        md.sizes(sizes),
        "## PyBullet: do the reported optima hold?",
        md.hold(hold),
        "## Joint-axis torques τ ∈ R^16 (eq. 13): not built, and why",
        TORQUES_NOTE,
    ]
    return "\n\n".join(parts) + "\n"
