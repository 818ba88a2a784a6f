"""Structure updates of the general network (`training.general.updates`): a row runs its own structure's update
and no other's, the update is W + B·A in every layer, a structure without one gets the shared network bit for bit,
the fit keeps an update only where it lowers the validation loss, the checkpoint round trip (factors included,
covered by the content hash), the guesser, and the pipeline on top of a shared model folder."""

from __future__ import annotations

import collections
import functools

import numpy as np
import pytest
import torch

from solvers import PostureProblem, coman
from solvers.errors import MolEnvError
from solvers.tasks.general import structure_key
from training.errors import CheckpointError, TrainingError
from training.general.data import generator_tasks
from training.general.encoding import general_encoding
from training.general.guesser import GeneralGuesser
from training.general.model import N_OUT, GeneralConfig, GeneralNet, load_general_checkpoint, save_general_checkpoint
from training.general.train import fit_structure_updates
from training.general.updates import UpdatesConfig

HIDDEN = (16, 16)  # square 16 × 16 layers in the embedding: a transposed B·A would still run there


@functools.cache
def _encodings() -> tuple[np.ndarray, np.ndarray]:
    tasks = [t for _, t in generator_tasks(5, 60)]
    return np.stack([general_encoding(t) for t in tasks]), np.array([structure_key(t) for t in tasks])


def _with_updates(shared: GeneralNet, keys: tuple[str, ...], rank: int = 3) -> GeneralNet:
    net = GeneralNet(GeneralConfig(hidden=HIDDEN, structure_updates=keys, update_rank=rank))
    net.load_state_dict(shared.state_dict(), strict=False)
    return net.eval()


def _shared() -> GeneralNet:
    torch.manual_seed(0)
    return GeneralNet(GeneralConfig(hidden=HIDDEN)).eval()


def test_settings_are_checked():
    for bad in (
        {"structure_updates": ("pp_cx",), "update_rank": 2},
        {"structure_updates": ("pp_cf",), "update_rank": 0},
        {"structure_updates": ("pp_cf",), "update_rank": 2, "structure_heads": ("pp_cf",)},
        {"structure_updates": ("pp_cf",), "update_rank": 2, "architecture": "mlp"},
    ):
        with pytest.raises(MolEnvError):
            GeneralConfig(**bad)
    with pytest.raises(MolEnvError, match="rank"):
        UpdatesConfig(rank=0)


def test_an_update_changes_only_its_structures_rows():
    enc, keys = _encodings()
    mine, second = str(keys[0]), next(str(k) for k in keys if k != keys[0])
    shared = _shared()
    net = _with_updates(shared, (second, mine))  # the second key's update is left at its start (B = c = 0)
    e = torch.as_tensor(enc)
    with torch.no_grad():
        y0 = shared(e)
        torch.testing.assert_close(net(e), y0, rtol=1e-6, atol=1e-6)  # a new update: the shared net's numbers
        for p in net.mlp.updates[1].b.values():
            p.normal_()
        y = net(e)
    is_mine, none = keys == mine, (keys != mine) & (keys != second)
    assert is_mine.any() and none.any()
    assert torch.equal(y[none], y0[none])  # a structure without an update: the shared network, bit for bit
    torch.testing.assert_close(y[keys == second], y0[keys == second], rtol=1e-6, atol=1e-6)
    assert not torch.allclose(y[is_mine], y0[is_mine], atol=1e-3)
    with torch.no_grad():  # rows of the structure alone (every row updated) and in a mixed batch agree
        torch.testing.assert_close(net(e[is_mine]), y[is_mine])
        assert torch.equal(net(e[none]), shared(e[none]))


def test_the_update_is_w_plus_b_a_in_every_layer():
    """The updated rows equal a plain network whose every layer is W + B·A, b + c (merged by hand)."""
    enc, keys = _encodings()
    mine = str(keys[0])
    shared = _shared()
    net = _with_updates(shared, (mine,))
    update = net.mlp.updates[0]
    with torch.no_grad():
        for d in (update.b, update.c):
            for p in d.values():
                p.normal_(std=0.3)
    merged = _shared()
    state = merged.state_dict()
    for name in net.mlp.linear_shapes():
        part, i = name.split("_")
        state[f"mlp.{part}.{i}.weight"] = state[f"mlp.{part}.{i}.weight"] + update.b[name] @ update.a[name]
        state[f"mlp.{part}.{i}.bias"] = state[f"mlp.{part}.{i}.bias"] + update.c[name]
    merged.load_state_dict({k: v.detach() for k, v in state.items()})
    rows = torch.as_tensor(enc[keys == mine])
    with torch.no_grad():
        torch.testing.assert_close(net(rows), merged(rows), rtol=1e-5, atol=1e-5)
        assert not torch.allclose(net(rows), shared(rows), atol=1e-3)
    assert len(net.mlp.linear_shapes()) == 6  # embedding, torso and limb decoders: two linear layers each


def _fit_data() -> tuple[np.ndarray, np.ndarray, np.ndarray, GeneralNet, str]:
    """Four structures; the targets are the shared network's own outputs except one structure's, offset by 1
    standard deviation: only that structure's update can lower its validation loss (the others' is ~0)."""
    enc, keys = _encodings()
    common = [k for k, _ in collections.Counter(keys.tolist()).most_common(4)]
    enc, keys = enc[np.isin(keys, common)], keys[np.isin(keys, common)]
    shared = _shared()
    rng = np.random.default_rng(0)
    shared.set_stats(enc, rng.normal(size=(len(enc), N_OUT)), np.ones((len(enc), N_OUT), bool))
    with torch.no_grad():
        y = shared(torch.as_tensor(enc))
    offset = common[1]
    y[torch.as_tensor(keys == offset)] += 1.0
    targets = (y * shared.out_std + shared.out_mean).numpy().astype(float)
    return enc, keys, targets, shared, offset


def test_the_fit_keeps_an_update_only_where_it_lowers_the_validation_loss(tmp_path):
    enc, keys, targets, shared, offset = _fit_data()
    masks = np.ones_like(targets, dtype=bool)
    rows = np.arange(len(enc))
    before = {k: v.clone() for k, v in shared.state_dict().items()}
    config = UpdatesConfig(rank=2, lr=1e-2, epochs=40, patience=10, min_val=2)
    out, report = fit_structure_updates(shared, enc, targets, masks, rows, rows, config)
    assert all(torch.equal(v, shared.state_dict()[k]) for k, v in before.items())  # the shared net is untouched
    assert all(p.requires_grad for p in shared.parameters())
    assert set(report) == set(keys.tolist()) and report[offset]["kept"]
    assert report[offset]["val_loss"] < 0.5 * report[offset]["shared_val_loss"]
    assert out.config.structure_updates == (offset,) and out.config.update_rank == 2  # the others gained nothing
    assert all(not r["kept"] and r["best_epoch"] == -1 for k, r in report.items() if k != offset)
    e = torch.as_tensor(enc)
    with torch.no_grad():
        y, y0 = out(e), shared(e)
    other = keys != offset
    assert torch.equal(y[other], y0[other])
    save_general_checkpoint(tmp_path / "general.pt", out)
    loaded, _ = load_general_checkpoint(tmp_path / "general.pt")
    assert loaded.config == out.config
    for a, b in zip(out.predict(enc), loaded.predict(enc), strict=True):
        np.testing.assert_array_equal(a, b)
    payload = torch.load(tmp_path / "general.pt", weights_only=True)
    factors = [k for k in payload["state_dict"] if k.startswith("mlp.updates.0.")]
    assert len(factors) == 3 * 6  # A, B and c of each of the six layers
    payload["state_dict"]["mlp.updates.0.c.torso_2"] += 1.0  # edited in place: the content hash refuses it
    torch.save(payload, tmp_path / "edited.pt")
    with pytest.raises(CheckpointError):
        load_general_checkpoint(tmp_path / "edited.pt")
    with pytest.raises(TrainingError):  # updates are fitted on a shared network
        fit_structure_updates(out, enc, targets, masks, rows, rows, config)


def test_the_guesser_applies_an_update_only_to_its_structure():
    tasks = [t for _, t in generator_tasks(6, 8)] + [t for _, t in generator_tasks(6, 4, "held_out")]
    keys = [structure_key(t) for t in tasks]
    shared = _shared()
    net = _with_updates(shared, (keys[0],))
    with torch.no_grad():
        for p in net.mlp.updates[0].c.values():
            p.fill_(0.5)
    a, b = GeneralGuesser(shared).limbwise(tasks), GeneralGuesser(net).limbwise(tasks)
    for k, key in enumerate(keys):
        same = np.array_equal(a.x[k], b.x[k]) and np.array_equal(a.lam_g[k], b.lam_g[k])
        assert same == (key != keys[0]), key
    held_out = tasks[-1]
    problem = PostureProblem(coman(), held_out, "III")
    (g0,), (g1,) = (GeneralGuesser(n).guesses(problem, held_out) for n in (shared, net))
    np.testing.assert_array_equal(g0.x, g1.x)


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    from training.general.data import general_tasks, generate_general

    folder = tmp_path_factory.mktemp("updates") / "data"
    tasks = general_tasks(0, 12, 0, families=["standing"], structures=[])
    generate_general(folder, tasks, starts=1, workers=1, progress=False)
    return folder


def test_the_pipeline_on_a_base_model_gives_what_one_run_gives(data_dir, tmp_path):
    """`--base` with `--structure-updates` reproduces training the shared net and fitting its updates in one run,
    bit for bit; the shared weights are the base's; a base trained on other data is refused."""
    from training.general.pipeline import train_general_model
    from training.train import TrainConfig

    net_config, config = GeneralConfig(hidden=(8,)), TrainConfig(epochs=3, patience=3)
    updates = UpdatesConfig(rank=2, epochs=5, min_val=1)
    one = train_general_model(data_dir, tmp_path / "one", net_config, config, updates=updates)
    train_general_model(data_dir, tmp_path / "base", net_config, config)
    two = train_general_model(data_dir, tmp_path / "two", updates=updates, base=tmp_path / "base")
    assert list(one["structure_updates"]["structures"]) == ["pp_ff"]
    assert two["base"] == str(tmp_path / "base") and two["best_epoch"] == one["best_epoch"]
    assert two["structure_updates"] == one["structure_updates"]
    nets = {n: load_general_checkpoint(tmp_path / n / "general.pt")[0] for n in ("one", "base", "two")}
    s1, s2, sb = (nets[n].state_dict() for n in ("one", "two", "base"))
    assert s1.keys() == s2.keys() and all(torch.equal(s1[k], s2[k]) for k in s1)
    assert all(torch.equal(sb[k], s2[k]) for k in sb)
    with pytest.raises(TrainingError, match="other data"):
        train_general_model(data_dir, tmp_path / "three", updates=updates, base=tmp_path / "base", fraction=0.5)
    with pytest.raises(TrainingError, match="heads or updates"):
        train_general_model(data_dir, tmp_path / "four", updates=updates, base=tmp_path / "two")


def test_the_inference_sums_follow_a_change_of_the_weights_memory():
    """The sums W + B·A kept for inference are made again when a tensor they came from gets new memory without a
    new version: a dtype change (`net.double()`) and `vector_to_parameters`; each prediction equals the one
    computed with autograd on (no kept sums)."""
    enc, keys = _encodings()
    two = (str(keys[0]), next(str(k) for k in keys if k != keys[0]))
    net = _with_updates(_shared(), two)
    with torch.no_grad():
        for p in (*net.mlp.updates[0].b.values(), *net.mlp.updates[1].b.values()):
            p.normal_()
    rows = torch.as_tensor(enc[keys == two[0]])

    def fresh(x: torch.Tensor) -> torch.Tensor:
        with torch.enable_grad():
            return net(x).detach()

    with torch.no_grad():
        net(rows)  # the sums are kept
        torch.nn.utils.vector_to_parameters(torch.nn.utils.parameters_to_vector(net.parameters()) * 1.5,
                                            net.parameters())  # fmt: skip
        torch.testing.assert_close(net(rows), fresh(rows))
        net.double()
        y = net(rows.double())
        assert y.dtype == torch.float64
        torch.testing.assert_close(y, fresh(rows.double()))
        both = torch.as_tensor(enc[np.isin(keys, two)]).double()  # two structures' updates in one batch
        y = net(both)
        assert y.dtype == torch.float64
        torch.testing.assert_close(y, fresh(both))


def test_a_base_folder_is_not_its_own_output(data_dir, tmp_path):
    """`--base X --out X` would replace the shared network of X by the network with its updates (and X could no
    longer serve as a --base): refused before any work, X unchanged."""
    from training.general.pipeline import train_general_model
    from training.train import TrainConfig

    base = tmp_path / "base"
    train_general_model(data_dir, base, GeneralConfig(hidden=(8,)), TrainConfig(epochs=2, patience=2))
    before = {p.name: p.read_bytes() for p in base.iterdir() if p.is_file()}
    for out in (base, tmp_path / "." / "base"):
        with pytest.raises(TrainingError, match="is the --out folder"):
            train_general_model(data_dir, out, updates=UpdatesConfig(rank=2, epochs=2, min_val=1), base=base)
    assert {p.name: p.read_bytes() for p in base.iterdir() if p.is_file()} == before


def test_a_base_without_its_training_record_is_one_error(data_dir, tmp_path):
    """A base folder whose train.json lacks a field of the shared network's training record (copied into the new
    train.json) is a TrainingError naming it, not a KeyError traceback."""
    import json

    from training.general.pipeline import train_general_model
    from training.train import TrainConfig

    base = tmp_path / "base"
    train_general_model(data_dir, base, GeneralConfig(hidden=(8,)), TrainConfig(epochs=2, patience=2))
    record = json.loads((base / "train.json").read_text())
    del record["wall_time_s"]
    (base / "train.json").write_text(json.dumps(record))
    with pytest.raises(TrainingError, match="wall_time_s"):
        train_general_model(data_dir, tmp_path / "out", updates=UpdatesConfig(rank=2, epochs=2, min_val=1), base=base)
