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


# -- no import cycle between the project's modules ---------------------------------------------------------
def module_name(path: Path, root: Path = ROOT) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def project_imports(path: Path, modules: set[str], root: Path = ROOT) -> set[str]:
    """The project modules `path` imports, anywhere in the file (a lazy import inside a function counts, and so
    does one under TYPE_CHECKING): `from a.b import c` is a.b.c when that is a module, else a.b."""
    tree = ast.parse(path.read_text(), filename=str(path))
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name in modules}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0 and node.module in modules:
            subs = {f"{node.module}.{a.name}" for a in node.names} & modules
            out |= subs if subs else {node.module}
    return out - {module_name(path, root)}


def import_graph(root: Path) -> dict[str, set[str]]:
    paths = [p for layer in LAYERS for p in (root / layer).rglob("*.py") if ".venv" not in p.parts]
    modules = {module_name(p, root) for p in paths}
    return {module_name(p, root): project_imports(p, modules, root) for p in paths}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One cycle per strongly connected component of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_import_cycle_between_the_projects_modules():
    """Package faces (`__init__.py` that only hand names on) count as modules: a face that imports a module
    importing the face is a cycle too. `solvers/__init__.py` resolves its names lazily, through importlib."""
    assert cycles(import_graph(ROOT)) == []


def test_the_cycle_check_sees_a_cycle_through_a_lazy_import(tmp_path):
    pkg = tmp_path / "solvers"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from solvers.b import g\n")
    (pkg / "b.py").write_text("def g():\n    from solvers.a import f\n")
    (pkg / "c.py").write_text("import solvers.a\n")
    for layer in LAYERS[1:]:
        (tmp_path / layer).mkdir()
    assert cycles(import_graph(tmp_path)) == [["solvers.a", "solvers.b"]]
