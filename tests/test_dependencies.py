"""The dependency direction: solvers ← mol_env ← training ← eval; nothing points backwards.

solvers (robot model, tasks, NLPs) imports neither gym nor torch. Checked on the source with `ast`, so a lazy
import inside a function counts too.
"""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ["solvers", "mol_env", "training", "eval"]
FORBIDDEN_IN_SOLVERS = {"gymnasium", "gym", "torch", "stable_baselines3", "pybullet"}


def imported_top_levels(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


@pytest.mark.parametrize("layer", LAYERS)
def test_no_backward_imports(layer):
    later = set(LAYERS[LAYERS.index(layer) + 1 :])
    offenders = {
        str(p.relative_to(ROOT)): sorted(imported_top_levels(p) & later)
        for p in (ROOT / layer).rglob("*.py")
        if imported_top_levels(p) & later
    }
    assert offenders == {}


def test_solvers_import_no_gym_torch_or_simulator():
    offenders = {
        str(p.relative_to(ROOT)): sorted(imported_top_levels(p) & FORBIDDEN_IN_SOLVERS)
        for p in (ROOT / "solvers").rglob("*.py")
        if imported_top_levels(p) & FORBIDDEN_IN_SOLVERS
    }
    assert offenders == {}


def test_the_check_sees_a_backward_import(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    from eval.plot import plot_posture\n    import torch.nn\n")
    assert {"eval", "torch"} <= imported_top_levels(bad)


def test_public_names_of_solvers_resolve_lazily():
    """`solvers/__init__.py` resolves its names on first use (so `mol-env --help` loads no casadi)."""
    import solvers

    assert sorted(solvers.__all__) == sorted(solvers._MODULE_OF)
    for name in solvers.__all__:
        module = importlib.import_module(f"solvers.{solvers._MODULE_OF[name]}")
        assert getattr(solvers, name) is getattr(module, name)
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        solvers.nope  # noqa: B018
