"""The shipped models (training/pretrained/) load and serve `init="learned" | "knn" | "rl"` out of the box."""

from __future__ import annotations

import pytest

from solvers import PostureProblem, canonical_task, coman
from solvers.starts import registered_providers
from training.pretrained import PRETRAINED_DIR, knn_provider, learned_provider


def test_the_shipped_files_are_small_and_registered():
    """Every shipped model folder (coman's files at the top, g1/, general/, rl/) stays under 10 MB, the shipped
    models under 16 MB in all; sizes are summed by path (file names repeat across the folders)."""
    sizes = {p: p.stat().st_size for p in PRETRAINED_DIR.rglob("*") if p.is_file()}
    assert {"warmstart.pt", "knn.npz", "train.json", "policy.zip", "policy.json"} <= {p.name for p in sizes}
    folders: dict[str, int] = {}
    for path, size in sizes.items():
        rel = path.relative_to(PRETRAINED_DIR)
        key = rel.parts[0] if len(rel.parts) > 1 else "."
        folders[key] = folders.get(key, 0) + size
    assert {".", "g1", "general", "rl"} <= set(folders)
    assert max(folders.values()) < 10e6, folders
    assert sum(sizes.values()) < 16e6, sum(sizes.values())
    assert {"learned", "knn", "rl"} <= set(registered_providers())  # the package's entry points


def test_the_shipped_network_and_memory_know_all_six_families():
    assert len(learned_provider().families) == 6 and len(knn_provider().families) == 6


@pytest.mark.parametrize("init", ["learned", "knn", "rl"])
def test_named_starts_solve_a_canonical_task(init):
    problem = PostureProblem(coman(), canonical_task("stairs_walls"), variant="III")
    sol = problem.solve(init=init, seed=0)
    random = problem.solve(seed=0)
    assert sol.success and sol.guess["source"] == init and sol.start != "random_fallback"
    if init != "rl":  # the network and the memory carry multipliers: the warm path, few iterations
        assert sol.start == "warm" and sol.iterations < random.iterations / 3
