"""The mutation targets table (tests/mutation/targets.toml) names files that exist: after a module or a test file
moves, this fails until the table follows, so `make mutation` never runs on a stale path."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.mutation.run import ROOT, check_paths, load_targets, module_of

TARGETS, EQUIVALENT = load_targets()


@pytest.mark.parametrize("target", TARGETS, ids=[t["name"] for t in TARGETS])
def test_each_target_names_existing_modules_and_tests(target: dict) -> None:
    assert target["modules"] and target["tests"], target["name"]
    for rel in [*target["modules"], *target["tests"]]:
        assert (ROOT / rel).is_file(), f"{target['name']}: {rel} does not exist"
    check_paths(target)


def test_every_equivalent_mutant_belongs_to_a_target_and_has_a_reason() -> None:
    modules = {m for t in TARGETS for m in t["modules"]}
    for mutant, reason in EQUIVALENT.items():
        assert module_of(mutant) in modules, mutant
        assert len(reason) > 20, mutant


def test_a_stale_path_is_caught(tmp_path: Path) -> None:
    table = tmp_path / "targets.toml"
    table.write_text('[[target]]\nname = "gone"\nmodules = ["solvers/no_such_module.py"]\ntests = ["tests/x.py"]\n')
    (target,), _ = load_targets(table)
    with pytest.raises(SystemExit, match=r"target 'gone' names files that do not exist: \['solvers/no_such_module"):
        check_paths(target)
