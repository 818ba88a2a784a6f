"""`VerifyReport` and its table from hand-built reports: JSON (NaN/inf as null, numpy as lists), the round
trip, the failed list, the verdict line, and every number format of the table."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from eval.verify.report import REPORT_SCHEMA, Criterion, Thresholds, VerifyReport, format_report_table


def _report(**changes) -> VerifyReport:
    criteria = [
        Criterion("base_drift", 0.00123, 0.01, True, "m", "d"),
        Criterion("base_rotation", 0.456, 1.0, True, "deg"),
        Criterion("slip", 0.0072, 0.005, False, "m", "mm: rleg 7.20"),
        Criterion("open_loop", 0.01234, 0.01, False, "fraction of feed-forward"),
        Criterion("pd_share", 0.0456, 0.15, True),
        Criterion("total_force", 0.0123, 0.05, True),
        Criterion("contact_forces", math.inf, 0.05, False),
        Criterion("unexpected_contacts", 2.0, 0.0, False, "count"),
    ]
    fields = {
        "task": "standing",
        "robot": "coman",
        "passed": False,
        "criteria": criteria,
        "figures": {"slip_m": {"rleg": np.float64(0.0072)}, "forces": np.array([1.0, 2.0]), "bad": math.nan},
        "settings": {"pair": (1, 2), 3: "three"},
        "joint_angles": {"rleg_middle": 0.5},
        "range_violations": {"rleg_middle": 0.01},
        "scene": [{"kind": "ground"}],
        "solution_success": False,
        "notes": ["a note"],
    }
    return VerifyReport(**{**fields, **changes})


def test_thresholds_are_the_documented_defaults() -> None:
    assert Thresholds().to_dict() == {
        "base_drift_m": 0.01,
        "base_rotation_deg": 1.0,
        "slip_m": 0.005,
        "contact_fraction": 0.95,
        "loaded_contact": 0.02,
        "pd_share": 0.15,
        "open_loop_share": 0.01,
        "total_force_error": 0.05,
        "contact_force_error": 0.05,
        "unexpected_force_n": 0.1,
        "range_tol_rad": 1e-3,
        "statics_residual": 1e-3,
    }


def test_failed_criterion_lookup_and_verdict() -> None:
    rep = _report()
    assert rep.failed == ["slip", "open_loop", "contact_forces", "unexpected_contacts"]
    assert rep.criterion("pd_share").value == 0.0456
    with pytest.raises(KeyError, match="nope"):
        rep.criterion("nope")
    assert rep.summary() == "standing: FAIL (slip, open_loop, contact_forces, unexpected_contacts)"
    ok = _report(passed=True, criteria=[Criterion("slip", 0.001, 0.005, True)])
    assert ok.summary() == "standing: PASS" and ok.failed == []


def test_json_is_strict_and_round_trips(tmp_path) -> None:
    rep = _report()
    path = tmp_path / "r.json"
    text = rep.to_json(path, indent=1)
    assert path.read_text() == text and text.startswith('{\n "schema"')
    data = json.loads(text)  # strict JSON: no NaN / Infinity
    assert "NaN" not in text and "Infinity" not in text
    assert data["schema"] == REPORT_SCHEMA == "mol_env.verify/1"
    assert data["failed"] == rep.failed and data["passed"] is False and data["solution_success"] is False
    assert data["criteria"][6] == {
        "name": "contact_forces",
        "value": None,
        "threshold": 0.05,
        "passed": False,
        "unit": "",
        "detail": "",
    }
    assert data["criteria"][2] == {
        "name": "slip",
        "value": 0.0072,
        "threshold": 0.005,
        "passed": False,
        "unit": "m",
        "detail": "mm: rleg 7.20",
    }
    assert data["figures"] == {"slip_m": {"rleg": 0.0072}, "forces": [1.0, 2.0], "bad": None}
    assert data["settings"] == {"pair": [1, 2], "3": "three"}
    assert data["joint_angles"] == {"rleg_middle": 0.5} and data["range_violations"] == {"rleg_middle": 0.01}
    assert data["scene"] == [{"kind": "ground"}] and data["notes"] == ["a note"]
    assert data["task"] == "standing" and data["robot"] == "coman"
    back = VerifyReport.from_dict(data)
    assert math.isnan(back.criterion("contact_forces").value)  # null comes back as NaN
    assert back.criterion("slip").unit == "m" and back.criterion("slip").detail == "mm: rleg 7.20"
    assert back.to_dict() == data
    assert back.solution_success is False and back.notes == ["a note"] and back.scene == [{"kind": "ground"}]
    assert rep.to_json() == json.dumps(rep.to_dict(), indent=2)


def test_from_dict_defaults_for_a_minimal_record() -> None:
    rep = VerifyReport.from_dict({"task": "t", "robot": "r", "passed": True})
    assert rep.criteria == [] and rep.figures == {} and rep.settings == {} and rep.scene == []
    assert rep.solution_success is True and rep.notes == [] and rep.joint_angles == {}
    c = VerifyReport.from_dict(
        {
            "task": "t",
            "robot": "r",
            "passed": True,
            "criteria": [{"name": "a", "value": 1, "threshold": 2, "passed": 1}],
        }
    ).criteria[0]
    assert (c.name, c.value, c.threshold, c.passed, c.unit, c.detail) == ("a", 1.0, 2.0, True, "", "")


def test_table_formats_each_column_and_marks_failures() -> None:
    table = format_report_table({"standing": _report(), "other": _report(passed=True, criteria=[])})
    lines = table.splitlines()
    header = lines[0].split("  ")
    assert [h.strip() for h in header if h.strip()] == [
        "task",
        "drift [mm]",
        "rot [deg]",
        "slip [mm]",
        "open loop",
        "PD share",
        "ΣF err",
        "F err",
        "unexp.",
        "result",
    ]
    assert set(lines[1]) == {"-", " "}
    row = lines[2].split()
    assert row[:9] == ["standing", "1.23", "0.46", "7.20*", "1.23%*", "4.6%", "1.2%", "-*", "2*"]
    assert lines[2].endswith("FAIL: slip, open_loop, contact_forces, unexpected_contacts")
    assert lines[3].split()[:9] == ["other", "-", "-", "-", "-", "-", "-", "-", "-"]
    assert lines[3].rstrip().endswith("PASS")
    widths = [len(x) for x in lines[0].split("  ")]
    assert all(len(line.rstrip()) <= sum(widths) + 2 * (len(widths) - 1) for line in lines)
    assert lines[2].index("1.23") == lines[0].index("drift [mm]")  # columns are aligned


def test_a_passing_report_and_a_held_failure_keep_their_two_verdicts() -> None:
    """`passed` (every criterion) and `solution_success` (the solver's own verdict) are separate: a passing
    report has both True; a solved posture that PyBullet does not hold has True and False. Both survive the JSON
    as booleans, and the table reads each figure at its scale (a PD share of 50 % is "50.0%")."""
    held = [Criterion("pd_share", 0.5, 0.6, True)]
    for passed, success in ((True, True), (False, True)):
        rep = _report(passed=passed, solution_success=success, criteria=held)
        data = rep.to_dict()
        assert data["passed"] is passed and data["solution_success"] is success
        back = VerifyReport.from_dict(json.loads(json.dumps(data)))
        assert back.passed is passed and back.solution_success is success
    lines = format_report_table({"standing": _report(passed=True, criteria=held)}).splitlines()
    assert lines[0].startswith("task      drift [mm]")  # headers left-aligned in their columns
    assert lines[2].split()[:6] == ["standing", "-", "-", "-", "-", "50.0%"] and lines[2].rstrip().endswith("PASS")
