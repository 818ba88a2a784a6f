"""The checkpoint's content hash covers its metadata, not only its weights: a file whose metadata is edited in
place (and still loads) is refused. A tiny untrained network of the real standing head is enough (no data)."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from training.checkpoint import CHECKPOINT_SCHEMA, load_checkpoint, save_checkpoint
from training.dataset_store import family_layout
from training.errors import CheckpointError
from training.model import HeadSpec, NetConfig, WarmStartNet


@pytest.fixture(scope="module")
def saved(tmp_path_factory) -> Path:
    layout, sizes = family_layout("standing")
    net = WarmStartNet(
        NetConfig(hidden=(8,), candidates=1),
        {"standing": HeadSpec(sizes["n_variables"], sizes["n_constraints"], layout)},
    )
    return save_checkpoint(tmp_path_factory.mktemp("ckpt") / "net.pt", net, {"epochs": 3}, extra={"dataset": "d1"})


def _edited(src: Path, dst: Path, edit) -> Path:
    payload = torch.load(src, weights_only=True)
    edit(payload["meta"])
    torch.save(payload, dst)
    return dst


def test_an_intact_checkpoint_loads(saved: Path) -> None:
    _, meta = load_checkpoint(saved)
    assert meta["schema"] == CHECKPOINT_SCHEMA and meta["train_config"] == {"epochs": 3}
    assert meta["extra"] == {"dataset": "d1"}


@pytest.mark.parametrize(
    ("what", "edit"),
    [
        ("training config", lambda m: m["train_config"].update(epochs=300)),
        ("dataset record", lambda m: m["extra"].update(dataset="another")),
        ("package versions", lambda m: m["versions"].update(torch="0.0")),
        ("network config", lambda m: m["net_config"].update(wta_spread=0.5)),
    ],
)
def test_a_checkpoint_with_edited_metadata_is_refused(saved: Path, tmp_path: Path, what: str, edit) -> None:
    """Each edit leaves a file torch still loads, with weights that still fit; only the hash tells."""
    path = _edited(saved, tmp_path / "edited.pt", edit)
    with pytest.raises(CheckpointError, match="modified after it was saved"):
        load_checkpoint(path)


def _resigned(src: Path, dst: Path, edit) -> Path:
    """An edited payload whose content hash is recomputed: a consistent file that only the later checks judge."""
    from training.checkpoint import _content_hash

    payload = torch.load(src, weights_only=True)
    edit(payload)
    payload["content_sha256"] = _content_hash(payload["meta"], payload["state_dict"])
    torch.save(payload, dst)
    return dst


def test_what_a_checkpoint_records(saved: Path) -> None:
    from solvers import coman
    from training.versions import PACKAGES, robot_fingerprint

    payload = torch.load(saved, weights_only=True)
    assert set(payload) == {"meta", "state_dict", "content_sha256"} and len(payload["content_sha256"]) == 64
    meta = payload["meta"]
    layout, sizes = family_layout("standing")
    assert meta["heads"] == {"standing": {"n_x": sizes["n_variables"], "n_g": sizes["n_constraints"], "layout": layout}}
    assert meta["robot"] == "coman" and meta["robot_fingerprint"] == robot_fingerprint(coman())
    assert meta["encoding_version"] == 1 and set(meta["versions"]) == set(PACKAGES)
    assert meta["net_config"] == NetConfig(hidden=(8,), candidates=1).to_dict()
    net, loaded = load_checkpoint(saved)
    assert not net.training and loaded == meta
    assert set(net.state_dict()) == set(payload["state_dict"])
    for key, t in net.state_dict().items():
        assert torch.equal(t, payload["state_dict"][key]), key


def test_defaults_when_saved_without_config_or_extra(tmp_path: Path) -> None:
    layout, sizes = family_layout("standing")
    net = WarmStartNet(
        NetConfig(hidden=(4,)), {"standing": HeadSpec(sizes["n_variables"], sizes["n_constraints"], layout)}
    )
    path = save_checkpoint(tmp_path / "plain.pt", net, extra={"pair": (1, 2)})
    meta = torch.load(path, weights_only=True)["meta"]
    assert meta["train_config"] == {} and meta["extra"] == {"pair": [1, 2]}  # JSON-normalised
    assert load_checkpoint(path)[1]["extra"] == {"pair": [1, 2]}


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda p: p.clear() or p.update(a=1), "is not a mol_env warm-start checkpoint"),
        (lambda p: p.pop("content_sha256"), r"no meta/state_dict/content_sha256"),
        (lambda p: p["meta"].update(schema="mol_env.warmstart_net/0"), "schema 'mol_env.warmstart_net/0' is not"),
        (lambda p: p.update(meta=[1]), "schema None is not 'mol_env.warmstart_net/1'"),
        (lambda p: p.update(state_dict={"w": [1.0]}), "its state_dict is not a mapping of tensors"),
        (lambda p: p.update(state_dict=[1]), "its state_dict is not a mapping of tensors"),
        (lambda p: p["meta"].pop("robot_fingerprint"), r"its metadata lacks \['robot_fingerprint'\]"),
        (lambda p: p["meta"].pop("heads"), r"its metadata lacks \['heads'\]"),
    ],
)
def test_a_file_that_is_not_an_intact_checkpoint_is_refused(saved: Path, tmp_path: Path, edit, message: str) -> None:
    payload = torch.load(saved, weights_only=True)
    edit(payload)
    torch.save(payload, tmp_path / "bad.pt")
    with pytest.raises(CheckpointError, match=message):
        load_checkpoint(tmp_path / "bad.pt")


def test_a_consistent_checkpoint_of_other_code_is_a_mismatch(saved: Path, tmp_path: Path) -> None:
    from dataclasses import replace

    from solvers import coman
    from training.errors import CheckpointMismatchError

    with pytest.raises(
        CheckpointMismatchError, match="trained for robot 'coman' with other parameters than this 'coman'"
    ):
        load_checkpoint(saved, robot=replace(coman(), height=1.2))
    with pytest.raises(CheckpointMismatchError, match="trained for robot 'other'"):
        load_checkpoint(_resigned(saved, tmp_path / "r.pt", lambda p: p["meta"].update(robot="other")))
    path = _resigned(saved, tmp_path / "e.pt", lambda p: p["meta"].update(encoding_version=0))
    with pytest.raises(CheckpointMismatchError, match="uses task encoding version 0, this code has 1"):
        load_checkpoint(path)
    path = _resigned(saved, tmp_path / "l.pt", lambda p: p["meta"]["heads"]["standing"]["layout"].update(x=1))
    with pytest.raises(CheckpointMismatchError, match="the solver layout of family 'standing' is not this code's"):
        load_checkpoint(path)
    path = _resigned(saved, tmp_path / "c.pt", lambda p: p["meta"]["net_config"].update(hidden=[9]))
    with pytest.raises(CheckpointError, match="the weights do not fit the stored network config"):
        load_checkpoint(path)


class _Payload:
    """A pickle that runs code when unpickled (it writes a marker file)."""

    def __init__(self, marker: str) -> None:
        self.marker = marker

    def __reduce__(self):
        return (Path.write_text, (Path(self.marker), "code ran"))


def test_a_pickle_with_code_in_it_is_never_run(tmp_path: Path) -> None:
    marker = tmp_path / "ran.txt"
    torch.save({"meta": _Payload(str(marker)), "state_dict": {}, "content_sha256": ""}, tmp_path / "evil.pt")
    with pytest.raises(
        CheckpointError, match=rf"^{tmp_path / 'evil.pt'} is not a readable checkpoint \(\d+ bytes; Unpickling"
    ):
        load_checkpoint(tmp_path / "evil.pt")
    assert not marker.exists()  # weights_only: the file's code was not executed
    with pytest.raises(CheckpointError) as err:
        load_checkpoint(tmp_path / "missing.pt")
    assert (
        str(err.value)
        == f"no checkpoint at {tmp_path / 'missing.pt'}; train one with `mol-env train --data DIR --out DIR`"
    )
    (tmp_path / "short.pt").write_bytes(b"PK\x03\x04 not a whole zip")
    with pytest.raises(CheckpointError) as err:
        load_checkpoint(tmp_path / "short.pt")
    assert str(err.value).startswith(f"{tmp_path / 'short.pt'} is not a readable checkpoint (")
    assert str(err.value).endswith("); retrain it or restore the original file") and "\n" not in str(err.value)


def test_the_hash_ignores_key_order_but_not_tensor_shapes(saved: Path, tmp_path: Path) -> None:
    payload = torch.load(saved, weights_only=True)
    payload["meta"] = dict(reversed(list(payload["meta"].items())))  # same content, other order
    torch.save(payload, tmp_path / "reordered.pt")
    net, _ = load_checkpoint(tmp_path / "reordered.pt")
    layout, _ = family_layout("standing")
    assert net.heads["standing"].layout == layout  # the stored layout comes back with the head
    payload = torch.load(saved, weights_only=True)
    key = next(k for k, t in payload["state_dict"].items() if t.dim() == 2 and t.shape[0] != t.shape[1])
    payload["state_dict"][key] = payload["state_dict"][key].reshape(payload["state_dict"][key].shape[::-1])
    torch.save(payload, tmp_path / "reshaped.pt")  # the same bytes in another shape
    with pytest.raises(CheckpointError, match="modified after it was saved"):
        load_checkpoint(tmp_path / "reshaped.pt")


def test_mismatch_messages_say_what_to_do(saved: Path, tmp_path: Path) -> None:
    from dataclasses import replace

    from solvers import coman
    from training.errors import CheckpointMismatchError

    with pytest.raises(CheckpointMismatchError) as err:
        load_checkpoint(saved, robot=replace(coman(), height=1.2))
    assert str(err.value).endswith(
        "retrain it on a dataset of this robot (`mol-env data generate`, then `mol-env train`)"
    )
    path = _resigned(saved, tmp_path / "e.pt", lambda p: p["meta"].update(encoding_version=0))
    with pytest.raises(CheckpointMismatchError) as err:
        load_checkpoint(path)
    assert str(err.value) == f"{path} uses task encoding version 0, this code has 1; retrain it (`mol-env train`)"
    path = _resigned(saved, tmp_path / "l.pt", lambda p: p["meta"]["heads"]["standing"]["layout"].update(x=1))
    with pytest.raises(CheckpointMismatchError, match=rf"^{path}: the solver layout of family 'standing'"):
        load_checkpoint(path)


def test_an_unreadable_file_is_reported_by_the_first_line_of_its_error_cut_at_200_characters(tmp_path: Path) -> None:
    """A file that is no pickle: torch's error (an UnpicklingError whose first line is longer than 200
    characters) is named with that line's first 200 characters; an empty file's error has no message, and the
    report then names the error's type alone."""
    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(b"x" * 50)
    with pytest.raises(Exception) as raw:  # what torch itself says about the file
        torch.load(garbage, weights_only=True)
    first = str(raw.value).splitlines()[0]
    assert len(first) > 200
    with pytest.raises(CheckpointError) as err:
        load_checkpoint(garbage)
    name = type(raw.value).__name__
    assert str(err.value) == (
        f"{garbage} is not a readable checkpoint (50 bytes; {name}: {first[:200]}); retrain it or restore the "
        "original file"
    )
    empty = tmp_path / "empty.pt"
    empty.write_bytes(b"")
    with pytest.raises(CheckpointError) as err:
        load_checkpoint(empty)
    assert (
        str(err.value)
        == f"{empty} is not a readable checkpoint (0 bytes; EOFError); retrain it or restore the original file"
    )
