"""Property (issue 14): whatever a dataset's `metadata.json` or a model folder's `train.json` holds, `mol-env` exits
2 with one line `error: ...` or does the work, never shows a traceback, and never overwrites a model folder it
cannot tell is its own.

Like `test_cli_fuzz.py`: valid files are mutated at random (keys dropped, values replaced by other types, NaN, inf,
huge numbers, numbers as strings, wrapped in lists; the file cut short or replaced by random bytes), with a bias
towards the top-level fields that the tools read, and given to the real CLI in-process.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from tests.eval.cli_run import assert_one_line_error, run_cli
from tests.eval.test_cli_fuzz import mutate, weird
from tests.training.safety_data import snapshot, tiny_dataset

EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", "60"))
TRAIN_FAST = ["--epochs", "1", "--patience", "1", "--hidden", "8", "--quiet"]


def _settings(n: int) -> Any:
    return settings(
        max_examples=n,
        deadline=None,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.function_scoped_fixture],
    )


@st.composite
def mutated(draw: st.DrawFn, base: Any) -> bytes:
    """`base` after 1 to 3 changes, mostly of fields at most 3 keys deep; sometimes cut short or random bytes."""
    return mutate(draw, base, one_in=15, shallow=3)


@pytest.fixture(scope="module")
def folders(tmp_path_factory) -> tuple[Path, Path]:
    root = tmp_path_factory.mktemp("data_fuzz")
    tiny_dataset(root / "data")
    res = run_cli("train", "--data", str(root / "data"), "--out", str(root / "model"), *TRAIN_FAST)
    assert res.returncode == 0, res.stderr
    return root / "data", root / "model"


def check(res: Any) -> None:
    event(f"exit {res.returncode}")
    if res.returncode == 2:
        assert_one_line_error(res)
    else:
        assert res.returncode == 0, (res.returncode, res.stderr)
        assert res.warnings == [], res.warnings


@_settings(EXAMPLES)
@given(data=st.data(), command=st.sampled_from(["info", "info", "train"]))
def test_any_metadata_gives_exit_2_or_the_work(folders, tmp_path_factory, data, command):
    dataset, _ = folders
    d = Path(shutil.copytree(dataset, tmp_path_factory.mktemp("meta") / "d"))
    base = json.loads((d / "metadata.json").read_text())
    (d / "metadata.json").write_bytes(data.draw(mutated(base)))
    if command == "info":
        check(run_cli("data", "info", str(d)))
    else:
        check(run_cli("train", "--data", str(d), "--out", str(d.parent / "m"), *TRAIN_FAST))


def _is_train_json(raw: bytes) -> bool:
    try:
        doc = json.loads(raw)
    except ValueError:
        return False
    return isinstance(doc, dict) and doc.get("schema") == "mol_env.train/1"


@_settings(max(10, EXAMPLES // 4))
@given(data=st.data(), marker=st.booleans(), schema=st.sampled_from(["keep", "keep", "drop", "replace"]))
def test_any_train_json_is_overwritten_only_in_a_folder_mol_env_wrote(folders, tmp_path_factory, data, marker, schema):
    dataset, model = folders
    m = Path(shutil.copytree(model, tmp_path_factory.mktemp("train") / "m"))
    if not marker:  # a model folder of an earlier version: only its train.json tells it is mol-env's
        (m / ".mol_env-model.json").unlink()
        (m / ".mol_env-model.lock").unlink(missing_ok=True)
    doc = json.loads((m / "train.json").read_text())
    if schema == "drop":
        del doc["schema"]
    elif schema == "replace":
        doc["schema"] = data.draw(weird)
    raw = data.draw(mutated(doc))
    (m / "train.json").write_bytes(raw)
    before = snapshot(m)
    res = run_cli("train", "--data", str(dataset), "--out", str(m), *TRAIN_FAST)
    check(res)
    ours = marker or _is_train_json(raw)
    event(f"folder is mol-env's: {ours}")
    assert (res.returncode == 0) == ours, res.stderr
    if res.returncode == 2:
        assert snapshot(m) == before  # refused: not a byte changed
    else:
        assert json.loads((m / "train.json").read_text())["schema"] == "mol_env.train/1"
