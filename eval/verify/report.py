"""`VerifyReport`: every figure of a hold test, the criteria with their thresholds, pass/fail, JSON."""

from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from solvers.atomic import write_text_atomic

REPORT_SCHEMA = "mol_env.verify/1"


@dataclass(frozen=True)
class Thresholds:
    """Pass/fail limits of the hold test (defaults documented here).

    Attributes:
        base_drift_m: largest displacement of the base point b during the run [m] (1 cm).
        base_rotation_deg: largest rotation of the torso during the run [deg] (1°).
        slip_m: largest tangential displacement of each contact point during the run [m] (5 mm).
        contact_fraction: share of samples in the final window in which each loaded contact carries load (0.95).
        loaded_contact: a contact counts as loaded when the solution's normal force exceeds this fraction of the
            body weight (2 %); an unloaded contact may lift off, as the solution allows (its force is still
            compared by contact_force_error).
        pd_share: Σ|τ_pd| / Σ|τ_ff + τ_pd|, the PD's share of the applied joint torque over the final window
            (15 %); symmetric in over- and under-estimates of the feed-forward where the contacts cannot absorb
            the error (see `eval.verify.hold`).
        open_loop_share: Σ|ê| / Σ|τ_ff| of the open-loop phase, ê the unbalanced joint torques [N·m] under the
            feed-forward alone (1 %; true optima read ≤ 0.63 %, a feed-forward off by 10 % ≥ 1.3 %).
        total_force_error: |Σ PyBullet contact forces − M g ẑ| / (M g) over the final window (5 %).
        contact_force_error: |F_pybullet − F_solution| / (M g) for each contact, final window (5 %).
        unexpected_force_n: a contact of any other link / surface pair counts from this normal force [N] (0.1).
        range_tol_rad: joint angles may exceed the model's range by this much [rad] (1e-3).
        statics_residual: the solution's own net force [N] and moment [N·m] / (M g) (1e-3): a posture that is
            not an equilibrium on paper is rejected before the simulator is asked.
    """

    base_drift_m: float = 0.01
    base_rotation_deg: float = 1.0
    slip_m: float = 0.005
    contact_fraction: float = 0.95
    loaded_contact: float = 0.02
    pd_share: float = 0.15
    open_loop_share: float = 0.01
    total_force_error: float = 0.05
    contact_force_error: float = 0.05
    unexpected_force_n: float = 0.1
    range_tol_rad: float = 1e-3
    statics_residual: float = 1e-3

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


@dataclass
class Criterion:
    """One check: `value` against `threshold` (pass when value ≤ threshold, or ≥ for "min" criteria)."""

    name: str
    value: float
    threshold: float
    passed: bool
    unit: str = ""
    detail: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "value": _finite(self.value),
            "threshold": _finite(self.threshold),
            "passed": bool(self.passed),
            "unit": self.unit,
            "detail": self.detail,
        }


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(float(x)) else None


@dataclass
class VerifyReport:
    """Result of `eval.verify.verify_solution`. A failed check is a report, not an exception.

    Attributes:
        task, robot: names from the solution.
        passed: every criterion passed.
        criteria: the checks in a fixed order (see `Thresholds`).
        figures: the measurements (drift [m], rotation [deg], slip [m] per contact, forces [N], PD share …).
        settings: duration, time step, gains, feed-forward on/off, friction scale, friction per contact.
        joint_angles: URDF joint → angle [rad] the robot was placed at; range_violations: excess [rad].
        scene: the surfaces; solution_success: the solver's own verdict; notes: free text.
    """

    task: str
    robot: str
    passed: bool
    criteria: list[Criterion] = field(default_factory=list)
    figures: dict[str, Any] = field(default_factory=dict)
    settings: dict[str, Any] = field(default_factory=dict)
    joint_angles: dict[str, float] = field(default_factory=dict)
    range_violations: dict[str, float] = field(default_factory=dict)
    scene: list[dict[str, Any]] = field(default_factory=list)
    solution_success: bool = True
    notes: list[str] = field(default_factory=list)

    @property
    def failed(self) -> list[str]:
        """Names of the criteria that failed."""
        return [c.name for c in self.criteria if not c.passed]

    def criterion(self, name: str) -> Criterion:
        for c in self.criteria:
            if c.name == name:
                return c
        raise KeyError(name)

    def to_dict(self) -> dict[str, Any]:
        return {
            "schema": REPORT_SCHEMA,
            "task": self.task,
            "robot": self.robot,
            "passed": bool(self.passed),
            "failed": self.failed,
            "criteria": [c.to_dict() for c in self.criteria],
            "figures": _jsonable(self.figures),
            "settings": _jsonable(self.settings),
            "joint_angles": _jsonable(self.joint_angles),
            "range_violations": _jsonable(self.range_violations),
            "scene": _jsonable(self.scene),
            "solution_success": bool(self.solution_success),
            "notes": list(self.notes),
        }

    def to_json(self, path: str | os.PathLike[str] | None = None, indent: int = 2) -> str:
        """The JSON text; also written atomically (temp file + os.replace) to `path` when given."""
        text = json.dumps(self.to_dict(), indent=indent)
        if path is not None:
            write_text_atomic(Path(path), text)
        return text

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> VerifyReport:
        crit = [
            Criterion(
                c["name"],
                _num(c["value"]),
                _num(c["threshold"]),
                bool(c["passed"]),
                c.get("unit", ""),
                c.get("detail", ""),
            )
            for c in data.get("criteria", [])
        ]
        return cls(
            task=data["task"],
            robot=data["robot"],
            passed=bool(data["passed"]),
            criteria=crit,
            figures=dict(data.get("figures", {})),
            settings=dict(data.get("settings", {})),
            joint_angles=dict(data.get("joint_angles", {})),
            range_violations=dict(data.get("range_violations", {})),
            scene=list(data.get("scene", [])),
            solution_success=bool(data.get("solution_success", True)),
            notes=list(data.get("notes", [])),
        )

    def summary(self) -> str:
        verdict = "PASS" if self.passed else f"FAIL ({', '.join(self.failed)})"
        return f"{self.task}: {verdict}"


def _num(x: Any) -> float:
    return math.nan if x is None else float(x)


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if hasattr(x, "tolist"):
        return _jsonable(x.tolist())
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    return x


TABLE_COLUMNS: tuple[tuple[str, str, str], ...] = (
    # header, criterion name, format (value scaled)
    ("drift [mm]", "base_drift", "mm"),
    ("rot [deg]", "base_rotation", "f2"),
    ("slip [mm]", "slip", "mm"),
    ("open loop", "open_loop", "pct2"),
    ("PD share", "pd_share", "pct"),
    ("ΣF err", "total_force", "pct"),
    ("F err", "contact_forces", "pct"),
    ("unexp.", "unexpected_contacts", "int"),
)


def _fmt(value: float, kind: str) -> str:
    if not math.isfinite(value):
        return "-"
    if kind == "mm":
        return f"{value * 1000:.2f}"
    if kind == "pct":
        return f"{value * 100:.1f}%"
    if kind == "pct2":
        return f"{value * 100:.2f}%"
    if kind == "int":
        return f"{int(value)}"
    return f"{value:.2f}"


def format_report_table(reports: dict[str, VerifyReport]) -> str:
    """A plain-text table: one row per task (key), the main figures and the verdict; a '*' marks a failure."""
    header = ["task", *[h for h, _, _ in TABLE_COLUMNS], "result"]
    rows = []
    for name, rep in reports.items():
        row = [name]
        for _, crit, kind in TABLE_COLUMNS:
            try:
                c = rep.criterion(crit)
            except KeyError:
                row.append("-")
                continue
            row.append(_fmt(c.value, kind) + ("" if c.passed else "*"))
        row.append("PASS" if rep.passed else "FAIL: " + ", ".join(rep.failed))
        rows.append(row)
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True))]
    lines.append("  ".join("-" * w for w in widths))
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    return "\n".join(lines)
