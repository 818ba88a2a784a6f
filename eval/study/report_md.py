"""The Markdown sections of the study report (`eval.study.report`), from the saved study summaries.

Every function takes the summaries as written by the study commands (`eval.study.convergence`, `.perturbation`,
`.objective`, `.sizes`, `.hold`) and returns Markdown text; nothing here solves or reads files.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

# The paper's numbers (Faraji & Ijspeert 2017, Sec. IV, Fig. 5 and 7; SNOPT, averages over 1000 trials)
PAPER_MS = {"vector II": 21.0, "vector II w/o torques": 12.0, "vector III": 46.0}
PAPER_JOINT_MS = (200.0, 500.0)
PAPER_RATIO = (10.0, 20.0)
FIG7_CLAIMS = {
    "A": "normal choice of parameters (as Fig. 5)",
    "B": "minimal and more uniform contact forces, often larger joint torques",
    "C": "slightly crouched postures; the force term is needed",
    "D": "still optimal postures, but not globally convergent",
    "E": "optimal and singular postures, ambiguous limb orientations (e.g. stair climbing)",
    "F": "crouched postures, faster convergence",
}


def table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A Markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.1f} %"


def ms(x: float | None) -> str:
    return "-" if x is None else f"{1e3 * x:.1f}"


def sci(x: float | None) -> str:
    return "-" if x is None else f"{x:.1e}"


def runs_by(summary: dict[str, Any], key: str = "model") -> dict[tuple[str, str], dict[str, Any]]:
    """{(model or config, variant): {task: row}}."""
    return {(r[key], r["variant"]): r["tasks"] for r in summary["runs"]}


def median_over_tasks(rows: dict[str, Any], field: str) -> float | None:
    vals = [r[field] for r in rows.values() if r.get(field) is not None]
    return float(np.median(vals)) if vals else None


def _unique_count(rows: dict[str, Any]) -> str:
    n = sum(bool(r["unique"]) for r in rows.values())
    one = sum(r.get("distinct_objectives") == 1 for r in rows.values())
    rates = [r["best_rate"] for r in rows.values() if r["best_rate"] is not None]
    lo, hi = (f"{min(rates) * 100:.0f}", f"{max(rates) * 100:.0f}") if rates else ("-", "-")
    span = f"{lo} %" if lo == hi else f"{lo}–{hi} %"
    return f"unique on {n} of {len(rows)} tasks, one optimum (objective) on {one} (best rate {span})"


def _ratio_span(ratios: dict[str, dict[str, float]]) -> str:
    vals = [r["time"] for r in ratios.values()]
    if not vals:
        return "-"
    return f"{np.median(vals):.2f}× (per task {min(vals):.2f}–{max(vals):.2f}×)"


def claims(
    conv: dict[str, Any], pert: dict[str, Any], obj: dict[str, Any], sizes: dict[str, Any], hold: dict[str, Any]
) -> str:
    """The per-claim table: the paper's claim next to this project's measurement."""
    c = runs_by(conv)
    rows = []
    for v, claim in (
        ("II", "vector: the same solution every time; joint space trapped in local minima"),
        ("III", "vector: a unique solution; joint space fails"),
    ):
        if ("vector", v) in c and ("joint", v) in c:
            rows.append(
                [
                    f"Fig. 5, variant {v}: {claim}",
                    f"vector {_unique_count(c[('vector', v)])}; joint {_unique_count(c[('joint', v)])}",
                ]
            )
    for v in ("II", "III"):
        if ("vector", v) in c:
            j = median_over_tasks(c[("joint", v)], "median_time_s") if ("joint", v) in c else None
            rows.append(
                [
                    f"time, variant {v}: vector {PAPER_MS[f'vector {v}']:.0f} ms, joint space "
                    f"{PAPER_JOINT_MS[0]:.0f}–{PAPER_JOINT_MS[1]:.0f} ms (SNOPT, mean)",
                    f"vector {ms(median_over_tasks(c[('vector', v)], 'median_time_s'))} ms, joint {ms(j)} ms "
                    "(IPOPT, median over tasks of the median)",
                ]
            )
        if conv.get("ratios", {}).get(v):
            rows.append(
                [
                    f"joint / vector time, variant {v}: about {PAPER_RATIO[0]:.0f}–{PAPER_RATIO[1]:.0f}×",
                    _ratio_span(conv["ratios"][v]),
                ]
            )
    o = runs_by(obj, "config")
    if ("C", "II") in o and obj.get("relative_time", {}).get("C", {}).get("II"):
        rel = float(np.median(list(obj["relative_time"]["C"]["II"].values())))
        vec = median_over_tasks(c[("vector", "II")], "median_time_s") if ("vector", "II") in c else None
        paper = PAPER_MS["vector II w/o torques"]
        rows.append(
            [
                f"time, variant II without torques (Q_τ = 0, Q_F = 1): {paper:.0f} ms, "
                f"{paper / PAPER_MS['vector II']:.2f}× variant II's {PAPER_MS['vector II']:.0f} ms",
                f"configuration C: {rel:.2f}× configuration A in the same run (median over tasks)"
                + ("" if vec is None else f", i.e. {1e3 * rel * vec:.1f} ms at the convergence study's {ms(vec)} ms")
                + f"; {ms(median_over_tasks(o[('C', 'II')], 'median_time_s'))} ms as measured in the objective run",
            ]
        )
    p = runs_by(pert)
    for v in pert["settings"]["variants"]:
        if ("vector", v) in p and ("joint", v) in p:
            rows.append(
                [
                    f"Fig. 6, variant {v}: vector unchanged, joint space jumps between minima"
                    + (" (the paper's Fig. 6 is variant III)" if v == "III" else ""),
                    f"vector {_unique_count(p[('vector', v)])}; joint {_unique_count(p[('joint', v)])}",
                ]
            )
    for cfg, claim in FIG7_CLAIMS.items():
        lines = [
            f"{v}: {_fig7_line(o, cfg, v, obj.get('relative_time', {}))}"
            for v in obj["settings"]["variants"]
            if (cfg, v) in o
        ]
        if lines:
            rows.append([f"Fig. 7 {cfg}: {claim}", "<br>".join(lines)])
    extra = {(r["model"], r["variant"]): (r["N"] - r["paper_N"], r["M"] - r["paper_M"]) for r in sizes["rows"]}
    rows.append(
        [
            "Table I: N / M per model and variant",
            "vector +{}/+{} (e3), joint +{}/+{} with torques (3-D joint moments, not τ ∈ R^16), +{}/+{} without".format(
                *extra[("vector", "II")], *extra[("joint", "II")], *extra[("joint", "II w/o torques")]
            ),
        ]
    )
    rates = ", ".join(f"{m} {h['passed']} of {h['tested']}" for m, h in hold["models"].items())
    rows.append([f"(not in the paper) the best optima hold in PyBullet, variant {hold['variant']}", rates])
    return table(["the paper", "here"], rows)


def _fig7_line(o: dict[tuple[str, str], Any], cfg: str, v: str, rel: dict[str, Any]) -> str:
    rows = o[(cfg, v)]
    ratio = [x for x in rel.get(cfg, {}).get(v, {}).values()]
    z = median_over_tasks(rows, "best_base_height_m")
    za = median_over_tasks(o[("A", v)], "best_base_height_m") if ("A", v) in o else None
    parts = [_unique_count(rows), f"time vs A {np.median(ratio):.2f}×" if ratio else "time vs A -"]
    if z is not None and za is not None:
        parts.append(f"base height {z:.3f} m (A {za:.3f} m; medians over tasks)")
    return "; ".join(parts)


def convergence(conv: dict[str, Any]) -> str:
    """Per task and variant, both models: success, best rate, uniqueness, times, iterations, ratio."""
    c = runs_by(conv)
    rows = []
    for v in conv["settings"]["variants"]:
        for t in conv["settings"]["tasks"]:
            vec, jnt = c.get(("vector", v), {}).get(t), c.get(("joint", v), {}).get(t)
            r = conv.get("ratios", {}).get(v, {}).get(t)
            cells = [t, v]
            for key, f in (("success_rate", pct), ("best_rate", pct)):
                cells.append(" / ".join(f(x[key]) if x else "-" for x in (vec, jnt)))
            cells.append(
                " / ".join(
                    (("yes" if x["unique"] else "no") + f" ({sci(x['max_std'])})") if x else "-" for x in (vec, jnt)
                )
            )
            cells.append(" / ".join(str(x.get("distinct_objectives", "-")) if x else "-" for x in (vec, jnt)))
            for x in (vec, jnt):
                cells.append(f"{ms(x['median_time_s'])} / {ms(x['p90_time_s'])}" if x else "-")
            cells.append(" / ".join(f"{x['median_iterations']:.0f}" if x else "-" for x in (vec, jnt)))
            cells.append(f"{r['time']:.2f}" if r else "-")
            rows.append(cells)
    head = [
        "task",
        "var",
        "success v / j",
        "best rate v / j",
        "unique (max std [m]) v / j",
        "optima v / j",
        "median / p90 ms vector",
        "median / p90 ms joint",
        "iters v / j",
        "time ratio j / v",
    ]
    return table(head, rows)


def perturbation(pert: dict[str, Any], conv: dict[str, Any] | None = None) -> str:
    """Per task, model and variant: the perturbation study's rows, with the convergence study's best objective."""
    p = runs_by(pert)
    best = {
        (r["variant"], t): row["best_objective"]
        for r in (conv or {"runs": []})["runs"]
        for t, row in r["tasks"].items()
    }
    rows = []
    for (m, v), tasks in p.items():
        for t, r in tasks.items():
            ref = best.get((v, t))
            low = r.get("lowest_objective")
            gap = "-" if ref is None or low is None else f"{low - ref:+.1e}"
            rows.append(
                [
                    t,
                    m,
                    v,
                    pct(r["success_rate"]),
                    pct(r["best_rate"]),
                    "yes" if r["unique"] else "no",
                    sci(r["max_std"]),
                    str(r["distinct_objectives"]),
                    gap,
                    f"{ms(r['median_time_s'])} / {ms(r['p90_time_s'])}",
                ]
            )
    head = [
        "task",
        "model",
        "var",
        "success",
        "best rate",
        "unique",
        "max std [m]",
        "optima",
        "lowest − convergence best",
        "median / p90 ms",
    ]
    return table(head, rows)


def objective(obj: dict[str, Any], metrics: dict[str, dict[str, dict[str, float]]] | None = None) -> str:
    """Per configuration, variant and task: the objective study's rows (and, where solved again, the lowest
    optimum's joint-torque RMS and contact-force spread)."""
    rel = obj.get("relative_time", {})
    rows = []
    for run in obj["runs"]:
        c, v = run["config"], run["variant"]
        for t, r in run["tasks"].items():
            x = (metrics or {}).get(f"{c}/{v}", {}).get(t)
            ratio = rel.get(c, {}).get(v, {}).get(t)
            rows.append(
                [
                    c,
                    v,
                    t,
                    pct(r["success_rate"]),
                    pct(r["best_rate"]),
                    "yes" if r["unique"] else "no",
                    sci(r["max_std"]),
                    str(r["distinct_objectives"]),
                    f"{ms(r['median_time_s'])} / {ms(r['p90_time_s'])}",
                    "-" if ratio is None else f"{ratio:.2f}",
                    "-" if r["best_base_height_m"] is None else f"{r['best_base_height_m']:.3f}",
                    "-" if x is None else f"{x['torque_rms_nm']:.2f}",
                    "-" if x is None else f"{x['force_spread']:.2f}",
                ]
            )
    head = [
        "cfg",
        "var",
        "task",
        "success",
        "best rate",
        "unique",
        "max std [m]",
        "optima",
        "median / p90 ms",
        "time vs A",
        "base z [m]",
        "τ RMS [N·m]",
        "force spread",
    ]
    return table(head, rows)


def configs(obj: dict[str, Any]) -> str:
    """The configurations and their weights."""
    seen: dict[str, Any] = {}
    for run in obj["runs"]:
        seen.setdefault(run["config"], run)
    rows = [
        [c, r["description"], *(f"{r['weights'][k]:g}" for k in ("torque", "force", "linear", "beta")), FIG7_CLAIMS[c]]
        for c, r in seen.items()
    ]
    return table(["cfg", "configuration", "Q_τ", "Q_F", "Q_lin", "β", "the paper says"], rows)


def sizes(sz: dict[str, Any]) -> str:
    rows = [[r["model"], r["variant"], f"{r['paper_N']} / {r['paper_M']}", f"{r['N']} / {r['M']}"] for r in sz["rows"]]
    return table(["model", "variant", "paper N / M", "here N / M"], rows)


def hold(h: dict[str, Any]) -> str:
    rows = []
    for m, d in h["models"].items():
        for t, r in d["tasks"].items():
            verdict = "holds" if r["passed"] else "fails: " + ", ".join(r["failed"])
            again = "yes" if r["reproduced"] else f"no (study {r['study_objective']})"
            rows.append([m, t, str(r["seed"]), f"{r['objective']:.6f}", again, verdict])
    rates = "; ".join(f"**{m}: {d['passed']} of {d['tested']} hold**" for m, d in h["models"].items())
    return table(["model", "task", "seed", "objective", "re-solve reproduces the study", "PyBullet"], rows) + (
        f"\n\n{rates} (variant {h['variant']}, the lowest optimum per task and model, `eval.verify.verify_solution`)."
    )
