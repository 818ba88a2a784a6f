"""Limbwise data: generated through solve_many into an owned folder, reloaded checked, never overwritten."""

from __future__ import annotations

import numpy as np
import pytest

from solvers import build_posture_nlp, coman
from training.errors import DatasetMismatchError, ForeignFolderError
from training.general.data import general_tasks, generate_general, load_general
from training.general.limbwise import Limbwise, from_limbwise


def test_generate_reload_and_refusals(tmp_path):
    tasks = general_tasks(0, 1, 1, families=["standing"], structures=["wall_right"])
    out = tmp_path / "data"
    path = generate_general(out, tasks, starts=1, workers=1, progress=False)
    data = load_general(out)
    assert len(data) == 2 and sorted(data.arrays["group"].tolist()) == ["standing", "wall_right"]
    assert not (out / "runs").exists()
    a = data.arrays
    for i, (_, task) in enumerate(tasks):  # each row maps back into its task's final-stage layout
        nlp = build_posture_nlp(coman(), task, joint_limits=True)
        lw = Limbwise(a["x"][i], a["lam_x"][i], a["lam_g"][i], a["x_mask"][i], a["g_mask"][i])
        x0, _, _ = from_limbwise(nlp, lw)
        assert a["x_mask"][i].sum() == nlp.n_variables
        np.testing.assert_allclose(np.linalg.norm(nlp.variables.get(x0, "rleg.x1")), 1.0, atol=1e-6)
    before = path.stat().st_mtime_ns
    assert generate_general(out, tasks, starts=1, workers=1, progress=False) == path  # finished: no work
    assert path.stat().st_mtime_ns == before
    with pytest.raises(DatasetMismatchError, match="another config"):
        generate_general(out, tasks, starts=2, workers=1, progress=False)
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    with pytest.raises(ForeignFolderError):
        generate_general(foreign, tasks, starts=1, workers=1, progress=False)
    assert (foreign / "notes.txt").read_text() == "mine"
