"""The dataset's integrity checks (training.dataset_store) on a hand-built shard: every refusal has its own
message, and an intact shard reads back bit for bit. No solver: the arrays are made up, the checks do not care
what the numbers mean, only that the file is the one the metadata describes."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from training.dataset_store import (
    DATASET_SCHEMA,
    METADATA_FILE,
    check_compatible,
    file_sha256,
    read_metadata,
    read_shard,
    regenerate_hint,
    shard_spec,
    write_metadata,
    write_shard,
)
from training.errors import CorruptDatasetError, DatasetError, DatasetMismatchError

N, K, NX, NG = 2, 3, 4, 5
LAYOUT = {"variables": {"b": [0, 3]}, "constraints": {"static.force": [0, 3]}}
CURRENT = {"robot": {"name": "coman", "fingerprint": "f" * 64}, "encoding": {"version": 1, "size": 59}}
DTYPES = {"f": np.float64, "e": np.float32, "b": bool, "i": np.int64}


def _arrays(n: int = N) -> dict[str, np.ndarray]:
    out = {}
    for key, (shape, kind) in shard_spec(n, K, NX, NG).items():
        if kind == "U":
            out[key] = np.full(shape, f"{key}-text")
        else:
            out[key] = (np.arange(int(np.prod(shape))).reshape(shape) % 3).astype(DTYPES[kind])
    out["success"] = out["start_success"].any(axis=1)  # consistent: a task is solved when one of its starts is
    return out


def _dataset(folder: Path, arrays: dict[str, np.ndarray] | None = None) -> dict:
    folder.mkdir(parents=True, exist_ok=True)
    digest = write_shard(folder / "standing.npz", arrays if arrays is not None else _arrays())
    meta = {
        "schema": DATASET_SCHEMA,
        "command": "mol-env data generate --out X --n-tasks 2",
        "config": {
            "families": ["standing"],
            "n_tasks": N,
            "starts": K,
            "seed": 0,
            "ranges": "default",
            "variant": "III",
        },
        "robot": dict(CURRENT["robot"]),
        "encoding": dict(CURRENT["encoding"]),
        "versions": {"mol_env": "0.1.0"},
        "counts": {"n_tasks": N, "n_success": int(_arrays()["success"].sum()), "n_solves": N * K},
        "times": {"solve_time_s_total": 0.5},
        "runs": {"bytes": 0, "kept": False},
        "families": {
            "standing": {
                "shard": "standing.npz",
                "sha256": digest,
                "bytes": (folder / "standing.npz").stat().st_size,
                "n_tasks": N,
                "n_success": int(_arrays()["success"].sum()),
                "sizes": {"n_variables": NX, "n_constraints": NG},
                "layout": LAYOUT,
            }
        },
    }
    write_metadata(folder, meta)
    return meta


def test_shard_spec_matches_the_documented_table() -> None:
    spec = shard_spec(7, 2, 10, 20)
    assert len(spec) == 22
    assert spec["encoding"] == ((7, 59), "e") and spec["x"] == ((7, 10), "f") and spec["lam_g"] == ((7, 20), "f")
    assert spec["lam_x"] == ((7, 10), "f") and spec["joints"] == ((7, 4, 3, 3), "f")
    assert spec["torso_frame"] == ((7, 3, 3), "f") and spec["base"] == ((7, 3), "f")
    assert spec["start_status"] == ((7, 2), "U") and spec["start_success"] == ((7, 2), "b")
    assert spec["task_index"] == ((7,), "i") and spec["success"] == ((7,), "b") and spec["at_best"] == ((7,), "f")


def test_an_intact_shard_reads_back_exactly(tmp_path: Path) -> None:
    meta = _dataset(tmp_path)
    assert read_metadata(tmp_path) == meta
    assert json.loads((tmp_path / METADATA_FILE).read_text()) == meta
    back = read_shard(tmp_path, "standing", meta, LAYOUT)
    for key, a in _arrays().items():
        assert back[key].dtype == a.dtype and np.array_equal(back[key], a), key
    assert (
        file_sha256(tmp_path / "standing.npz") == hashlib.sha256((tmp_path / "standing.npz").read_bytes()).hexdigest()
    )


def test_file_sha256_of_known_bytes(tmp_path: Path) -> None:
    (tmp_path / "abc").write_bytes(b"abc")
    assert file_sha256(tmp_path / "abc") == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    (tmp_path / "big").write_bytes(b"x" * (3 << 20))  # more than one 1 MiB block
    assert file_sha256(tmp_path / "big") == hashlib.sha256(b"x" * (3 << 20)).hexdigest()


def test_object_arrays_are_refused(tmp_path: Path) -> None:
    with pytest.raises(DatasetError, match="'task_json' holds Python objects"):
        write_shard(tmp_path / "s.npz", {"task_json": np.array([{"a": 1}], dtype=object)})
    assert not (tmp_path / "s.npz").exists()


@pytest.mark.parametrize(
    ("damage", "error", "message"),
    [
        ("flip", CorruptDatasetError, r"standing.npz is corrupt or truncated \(sha256"),
        ("truncate", CorruptDatasetError, "standing.npz is corrupt or truncated"),
        ("delete", CorruptDatasetError, "standing.npz is missing"),
        ("layout", DatasetMismatchError, "standing: the NLP layout in the metadata is not this code's"),
        ("family", DatasetError, r"has no family 'standing'; it holds \['walking'\]"),
    ],
)
def test_a_damaged_shard_is_refused(tmp_path: Path, damage: str, error: type, message: str) -> None:
    meta = _dataset(tmp_path)
    shard = tmp_path / "standing.npz"
    layout = LAYOUT
    if damage == "flip":
        raw = bytearray(shard.read_bytes())
        raw[len(raw) // 2] ^= 0x01
        shard.write_bytes(bytes(raw))
    elif damage == "truncate":
        shard.write_bytes(shard.read_bytes()[:-1])
    elif damage == "delete":
        shard.unlink()
    elif damage == "layout":
        layout = {**LAYOUT, "variables": {"b": [0, 4]}}
    else:
        meta["families"] = {"walking": meta["families"]["standing"]}
    with pytest.raises(error, match=message) as err:
        read_shard(tmp_path, "standing", meta, layout)
    assert type(err.value) is error
    if damage != "family":
        assert "regenerate with: mol-env data generate --out X --n-tasks 2 (into an empty --out)" in str(err.value)


def _with_checksum(tmp_path: Path, arrays: dict[str, np.ndarray]) -> dict:
    """A shard rewritten with other arrays, its checksum updated: only the shape/dtype checks can tell."""
    return _dataset(tmp_path, arrays)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda a: a.__setitem__("x", a["x"][:, :-1]), r"array 'x' is \(2, 3\) float64, .* needs \(2, 4\) of kind 'f'"),
        (lambda a: a.__setitem__("x", a["x"].astype(np.float32)), r"array 'x' is \(2, 4\) float32"),
        (lambda a: a.__setitem__("encoding", a["encoding"].astype(np.float64)), "array 'encoding' is"),
        (lambda a: a.__setitem__("success", a["success"].astype(np.int64)), "array 'success' is"),
        (lambda a: a.__setitem__("task_index", a["task_index"].astype(np.int32)), "array 'task_index' is"),
        (lambda a: a.__setitem__("status", a["status"].astype("S")), "array 'status' is"),
        (lambda a: a.__setitem__("start_seed", a["start_seed"][:, :2]), r"array 'start_seed' is \(2, 2\)"),
        (lambda a: a.__setitem__("lam_g", a["lam_g"][:, :4]), r"array 'lam_g' is \(2, 4\)"),
        (lambda a: a.pop("at_best"), r"lacks the arrays \['at_best'\]"),
    ],
)
def test_a_shard_of_the_wrong_shape_or_kind_is_refused(tmp_path: Path, change, message: str) -> None:
    arrays = _arrays()
    change(arrays)
    meta = _with_checksum(tmp_path, arrays)
    with pytest.raises(DatasetMismatchError, match=message):
        read_shard(tmp_path, "standing", meta, LAYOUT)


def test_the_task_count_comes_from_the_metadata(tmp_path: Path) -> None:
    meta = _dataset(tmp_path)
    meta["families"]["standing"]["n_tasks"] = 3
    with pytest.raises(DatasetMismatchError, match=r"array 'task_index' is \(2,\) int64, .* needs \(3,\)"):
        read_shard(tmp_path, "standing", meta, LAYOUT)


def test_metadata_problems_are_refused(tmp_path: Path) -> None:
    with pytest.raises(DatasetError, match="is not a folder; give the --out folder"):
        read_metadata(tmp_path / "nowhere")
    with pytest.raises(CorruptDatasetError, match=r"has no metadata\.json: the generation did not finish"):
        read_metadata(tmp_path)
    (tmp_path / METADATA_FILE).write_text('{"schema": ')
    with pytest.raises(CorruptDatasetError, match="cannot be read as JSON"):
        read_metadata(tmp_path)
    (tmp_path / METADATA_FILE).write_text(json.dumps({"schema": "mol_env.dataset/0"}))
    with pytest.raises(DatasetMismatchError, match=r"schema 'mol_env.dataset/0' is not 'mol_env.dataset/1'"):
        read_metadata(tmp_path)
    (tmp_path / METADATA_FILE).write_text("[1, 2]")
    with pytest.raises(DatasetMismatchError, match="schema 'list' is not"):
        read_metadata(tmp_path)
    with pytest.raises(ValueError):  # NaN is not JSON: metadata never holds it
        write_metadata(tmp_path, {"x": float("nan")})


def test_check_compatible(tmp_path: Path) -> None:
    meta = _dataset(tmp_path)
    check_compatible(meta, CURRENT)
    robot = {**meta, "robot": {"name": "coman", "fingerprint": "0" * 64}}
    with pytest.raises(DatasetMismatchError, match=r"robot 'coman' fingerprint 000000000000… is not this code's") as e:
        check_compatible(robot, CURRENT)
    assert "(the robot model changed)" in str(e.value) and "regenerate with: mol-env data generate --out X" in str(
        e.value
    )
    for enc in ({"version": 0, "size": 59}, {"version": 1, "size": 58}):
        with pytest.raises(DatasetMismatchError, match=r"task encoding version \d \(size \d+\) is not this code's 1"):
            check_compatible({**meta, "encoding": enc}, CURRENT)
    with pytest.raises(DatasetMismatchError, match=r"robot None fingerprint None.*; task encoding version None"):
        check_compatible({}, CURRENT)
    assert regenerate_hint({}) == "regenerate with: mol-env data generate ... (into an empty --out)"


def test_every_documented_array_is_in_the_spec() -> None:
    """The 22 keys of the module's table, in its order (a reader and a writer that both follow a misspelt spec
    would agree with each other, not with the documented format)."""
    assert list(shard_spec(1, 1, 1, 1)) == [
        *("task_index", "task_json", "encoding", "success", "objective", "status", "best_start", "best_seed"),
        *("x", "lam_g", "lam_x", "base", "torso_frame", "joints"),
        *("start_seed", "start_success", "start_objective", "start_iterations", "start_ipopt_time_s"),
        *("start_solve_time_s", "start_status", "at_best"),
    ]


def test_metadata_is_indented_json(tmp_path: Path) -> None:
    meta = _dataset(tmp_path)
    assert (tmp_path / METADATA_FILE).read_text() == json.dumps(meta, indent=2)


def test_a_shard_needing_pickle_or_not_an_npz_is_refused_even_with_its_checksum(tmp_path: Path) -> None:
    meta = _dataset(tmp_path)
    shard = tmp_path / "standing.npz"
    arrays = _arrays()
    arrays["task_json"] = np.array([{"a": 1}, {"b": 2}], dtype=object)  # loads only with pickle
    np.savez(shard, **arrays)
    meta["families"]["standing"]["sha256"] = file_sha256(shard)
    with pytest.raises(CorruptDatasetError, match=r"standing\.npz cannot be read as \.npz \(ValueError: .*pickle"):
        read_shard(tmp_path, "standing", meta, LAYOUT)
    shard.write_bytes(b"not a zip file at all")
    meta["families"]["standing"]["sha256"] = file_sha256(shard)
    with pytest.raises(CorruptDatasetError, match=r"cannot be read as \.npz \((BadZipFile|ValueError|OSError): "):
        read_shard(tmp_path, "standing", meta, LAYOUT)


def test_the_messages_quote_twelve_hex_digits_and_the_sizes(tmp_path: Path) -> None:
    meta = _dataset(tmp_path)
    shard = tmp_path / "standing.npz"
    size = shard.stat().st_size
    shard.write_bytes(shard.read_bytes()[:-1])
    digest, recorded = file_sha256(shard), meta["families"]["standing"]["sha256"]
    with pytest.raises(CorruptDatasetError) as err:
        read_shard(tmp_path, "standing", meta, LAYOUT)
    assert str(err.value) == (
        f"{shard} is corrupt or truncated (sha256 {digest[:12]}…, metadata {recorded[:12]}…, {size - 1} bytes, "
        f"metadata {size}); regenerate with: mol-env data generate --out X --n-tasks 2 (into an empty --out)"
    )
    other = {**meta, "robot": {"name": "coman", "fingerprint": "0123456789abcdef" * 4}}
    with pytest.raises(DatasetMismatchError) as err:
        check_compatible(other, CURRENT)
    assert str(err.value).startswith(
        "dataset does not fit this code: robot 'coman' fingerprint 0123456789ab… is not this code's 'coman' "
        "ffffffffffff… (the robot model changed); regenerate with:"
    )
    with pytest.raises(CorruptDatasetError) as err:
        read_metadata(tmp_path / "sub" if (tmp_path / "sub").mkdir() is None else tmp_path)
    assert str(err.value).endswith("rerun its `mol-env data generate ... --out` command to resume it")


@pytest.mark.parametrize(
    ("drop", "message"),
    [
        (("n_tasks",), r"array 'task_index' is \(2,\) int64, the metadata's layout needs \(-1,\)"),
        (("sizes",), r"array 'x' is \(2, 4\) float64, the metadata's layout needs \(2, -1\)"),
    ],
)
def test_an_entry_without_its_sizes_is_a_typed_refusal(tmp_path: Path, drop: tuple[str, ...], message: str) -> None:
    """A metadata entry without n_tasks or sizes matches no shard (the sizes read as -1), refused with the typed
    error, not a TypeError."""
    meta = _dataset(tmp_path)
    for key in drop:
        meta["families"]["standing"].pop(key)
    with pytest.raises(DatasetMismatchError, match=message):
        read_shard(tmp_path, "standing", meta, LAYOUT)
    meta["families"]["standing"]["sizes"] = {"n_variables": NX}  # n_constraints missing: lam_g cannot fit
    meta["families"]["standing"]["n_tasks"] = N
    with pytest.raises(DatasetMismatchError, match=r"array 'lam_g' is \(2, 5\) float64, .* needs \(2, -1\)"):
        read_shard(tmp_path, "standing", meta, LAYOUT)
