"""The probes of eval.bench.general_probes: the per-structure models serve their own structure's rows, the
multiplier scaling and the Gauss–Newton step act on a real guess (the low-rank updates are the product's,
tests/training/general/test_general_updates.py)."""

from __future__ import annotations

import numpy as np
import torch

from eval.bench.general_probes import PerStructure, gauss_newton, scaled
from solvers import PostureProblem, coman
from training.general.data import generator_tasks
from training.general.encoding import general_encoding
from training.general.heads import structure_keys


def test_per_structure_models_serve_only_their_structure(tmp_path):
    tasks = [t for _, t in generator_tasks(4, 12)]
    enc = np.stack([general_encoding(t) for t in tasks])
    keys = structure_keys(enc)
    mine = keys == keys[0]
    base = PerStructure(tmp_path)  # no file: every row is the base model's
    changed = {k: v.clone() for k, v in base.base.state_dict().items()}
    changed["mlp.limb.2.bias"] += 1.0
    torch.save(changed, tmp_path / f"{keys[0]}.pt")
    per = PerStructure(tmp_path)
    a, b = base.predict(enc), per.predict(enc)
    np.testing.assert_array_equal(a[0][~mine], b[0][~mine])
    assert not np.allclose(a[0][mine], b[0][mine])


def test_scaling_and_the_gauss_newton_step_on_a_real_guess():
    task = generator_tasks(4, 1)[0][1]
    problem = PostureProblem(coman(), task, "III")
    nlp = problem.stages[-1].nlp
    g0 = scaled(1.0).guesses(problem, task)[0]
    half = scaled(0.5).guesses(problem, task)[0]
    np.testing.assert_allclose(half.lam_g, 0.5 * g0.lam_g)
    gn = gauss_newton(1, inequalities=False).guesses(problem, task)[0]
    p = problem.parameters(task)
    import casadi as ca

    g = ca.Function("g", [nlp.w, nlp.p], [nlp.g])
    eq = np.asarray(nlp.lbg) == np.asarray(nlp.ubg)

    def violation(x: np.ndarray) -> float:
        return float(np.abs(np.asarray(g(x, p)).ravel()[eq] - np.asarray(nlp.lbg)[eq]).max())

    assert violation(gn.x) < 0.5 * violation(g0.x)  # one step toward the equality constraints


def test_the_low_rank_finetune_writes_only_a_folder_it_owns(tmp_path):
    """`finetune --part loraR` writes a model folder (general.pt, report.json) as `mol-env general train` does:
    a folder mol-env did not write, or the --base folder itself, is refused before any work, its files unchanged."""
    import pytest

    from eval.bench.general_probes import main
    from training.errors import ForeignFolderError

    foreign = tmp_path / "theirs"
    foreign.mkdir()
    (foreign / "general.pt").write_bytes(b"someone's model")
    args = ["finetune", "--data", str(tmp_path / "no_data"), "--part", "lora2"]
    with pytest.raises(ForeignFolderError):
        main([*args, "--base", str(tmp_path / "base"), "--out", str(foreign)])
    with pytest.raises(SystemExit, match="is the --base folder"):
        main([*args, "--base", str(foreign), "--out", str(foreign)])
    assert (foreign / "general.pt").read_bytes() == b"someone's model" and len(list(foreign.iterdir())) == 1
