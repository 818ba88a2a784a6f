"""`eval.bench.warm_paths`: the A/B of warm-start solver paths (tiny runs; the numbers are in docs/speed.md)."""

from __future__ import annotations

import json

import pytest

from eval.bench import warm_paths


def test_bench_reports_every_path_and_the_ratio_to_today(tmp_path):
    out = tmp_path / "wp.json"
    args = "--tasks 1 --ranges default --families single_support --refs 0 --paths today,tuned+project"
    warm_paths.main([*args.split(), "--neighbours", "0.02", "--json", str(out)])
    data = json.loads(out.read_text())
    table = data["ranges"]["default"]["single_support"]
    assert set(table) == {"today", "tuned+project"}
    assert table["today"]["success_rate"] == 1.0 and table["today"]["best_rate"] == 1.0
    assert table["today"]["median_ratio_vs_today"] == 1.0
    assert table["tuned+project"]["n"] == 1
    assert data["neighbours"]["default"]["all"]["today"]["n"] == 1


def test_unknown_path_is_an_error():
    with pytest.raises(SystemExit, match="unknown paths"):
        warm_paths.main(["--paths", "today,nonsense"])
