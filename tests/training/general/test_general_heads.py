"""Structure heads of the general network (`training.general.heads`): the key from the encoding, the dispatch
to a head, the fit that keeps a head only where it helps, and the checkpoint round trip."""

from __future__ import annotations

import collections
import functools

import numpy as np
import pytest
import torch

from solvers.errors import MolEnvError
from solvers.tasks.general import structure_key
from training.general.data import generator_tasks
from training.general.encoding import general_encoding
from training.general.heads import HeadsConfig, head_index, structure_codes, structure_keys
from training.general.model import N_OUT, GeneralConfig, GeneralNet, load_general_checkpoint, save_general_checkpoint
from training.general.train import fit_structure_heads


def test_the_key_from_the_encoding_is_the_generators_structure_key():
    tasks = [t for _, t in generator_tasks(3, 40)] + [t for _, t in generator_tasks(3, 20, "held_out")]
    keys = structure_keys(np.stack([general_encoding(t) for t in tasks]))
    expected = [structure_key(t).replace("_", "") for t in tasks]
    assert list(keys) == expected and len(set(expected)) > 8  # patches, points, reaches and free limbs all seen


def test_keys_are_checked():
    for bad in (["pp_cx"], ["ppcf"], ["pp_cf", "pp_cf"]):
        with pytest.raises(MolEnvError):
            GeneralConfig(structure_heads=tuple(bad))
    with pytest.raises(MolEnvError, match="limbs"):
        GeneralConfig(architecture="mlp", structure_heads=("pp_cf",))


@functools.cache
def _encodings() -> tuple[np.ndarray, np.ndarray]:
    tasks = [t for _, t in generator_tasks(5, 60)]
    return np.stack([general_encoding(t) for t in tasks]), np.array([structure_key(t) for t in tasks])


def test_a_head_decodes_only_its_structures_rows():
    enc, keys = _encodings()
    head = str(keys[0])
    torch.manual_seed(0)
    shared = GeneralNet(GeneralConfig(hidden=(16,))).eval()
    net = GeneralNet(GeneralConfig(hidden=(16,), structure_heads=(head, "fp_rr"))).eval()
    net.load_state_dict(shared.state_dict(), strict=False)
    idx = head_index(torch.as_tensor(enc), structure_codes(net.config.structure_heads))
    assert (idx == 0).tolist() == (keys == head).tolist() and (idx == 1).tolist() == (keys == "fp_rr").tolist()
    with torch.no_grad():
        net.mlp.torso_heads[0].weight.fill_(0.3)
        y, y0 = net(torch.as_tensor(enc)), shared(torch.as_tensor(enc))
    mine, other = keys == head, (keys != head) & (keys != "fp_rr")
    assert mine.any() and other.any()
    assert torch.equal(y[~mine & other], y0[~mine & other])  # other structures: the shared layers, bit for bit
    assert not torch.allclose(y[mine], y0[mine])


def test_the_fit_keeps_a_head_only_where_it_lowers_the_validation_loss(tmp_path):
    """Targets that depend on the structure where the shared layers are blind to it: pp_* rows get an offset the
    shared net (trained on every row) cannot fit; the fit gives pp structures a head that removes it."""
    enc, keys = _encodings()
    common = [k for k, _ in collections.Counter(keys.tolist()).most_common(4)]
    assert any(k.startswith("pp_") for k in common) and not all(k.startswith("pp_") for k in common)
    enc, keys = enc[np.isin(keys, common)], keys[np.isin(keys, common)]  # four structures: a fast fit
    rng = np.random.default_rng(0)
    torch.manual_seed(0)
    net = GeneralNet(GeneralConfig(hidden=(16,)))
    targets = rng.normal(scale=0.01, size=(len(enc), N_OUT))
    pp = np.char.startswith(keys.astype(str), "pp_")
    targets[pp] += 1.0  # the same offset for every pp_* structure
    masks = np.ones_like(targets, dtype=bool)
    net.set_stats(enc, targets, masks)
    rows = np.arange(len(enc))
    train, val = rows, rows  # the shared net is left untrained: the heads must learn the offset
    out, report = fit_structure_heads(
        net.eval(), enc, targets, masks, train, val, HeadsConfig(lr=5e-2, epochs=60, min_val=2)
    )
    kept = {k for k, r in report.items() if r["kept"]}
    assert kept == set(out.config.structure_heads)
    assert all(report[k]["val_loss"] < report[k]["shared_val_loss"] for k in kept)
    pp_keys = {k for k in report if k.startswith("pp_")}
    assert pp_keys and pp_keys <= kept
    e, want = torch.as_tensor(enc, dtype=torch.float32), net.standardise(targets[pp])
    with torch.no_grad():
        err_pp = float(((out(e)[pp] - want) ** 2).mean())
        err_shared = float(((net(e)[pp] - want) ** 2).mean())
    assert err_pp < 0.5 * err_shared
    save_general_checkpoint(tmp_path / "general.pt", out)
    loaded, _ = load_general_checkpoint(tmp_path / "general.pt")
    assert loaded.config.structure_heads == out.config.structure_heads
    for a, b in zip(out.predict(enc), loaded.predict(enc), strict=True):
        np.testing.assert_array_equal(a, b)


def test_the_pipeline_writes_the_heads_it_kept(tmp_path):
    from training.general.data import general_tasks, generate_general
    from training.general.pipeline import train_general_model
    from training.train import TrainConfig

    tasks = general_tasks(0, 12, 0, families=["standing"], structures=[])
    generate_general(tmp_path / "data", tasks, starts=1, workers=1, progress=False)
    heads = HeadsConfig(epochs=5, min_val=1)
    s = train_general_model(tmp_path / "data", tmp_path / "model", GeneralConfig(hidden=(8,)),
                            TrainConfig(epochs=3, patience=3), heads=heads)  # fmt: skip
    report = s["structure_heads"]["structures"]
    assert list(report) == ["pp_ff"] and s["structure_heads"]["config"] == heads.to_dict()
    net, _ = load_general_checkpoint(tmp_path / "model" / "general.pt")
    assert net.config.structure_heads == (("pp_ff",) if report["pp_ff"]["kept"] else ())


def test_training_with_the_structure_balance_stops_on_the_balanced_score():
    from training.general.data import GeneralData
    from training.general.limbwise import UNIVERSAL
    from training.general.train import _groups, balanced_validation, general_split, train_general, training_rows
    from training.train import TrainConfig

    enc, _ = _encodings()
    rng = np.random.default_rng(1)
    n, nx, ng = len(enc), UNIVERSAL.n_x, UNIVERSAL.n_g
    arrays = {"encoding": enc.astype(np.float32), "reference": np.zeros((n, 3)), "x": rng.normal(size=(n, nx)),
              "lam_x": np.zeros((n, nx)), "lam_g": rng.normal(size=(n, ng)), "x_mask": np.ones((n, nx), bool),
              "g_mask": np.ones((n, ng), bool)}  # fmt: skip
    data, config = GeneralData(arrays, {}), TrainConfig(epochs=3, patience=3, val_fraction=0.3)
    result = train_general(data, GeneralConfig(hidden=(8,), balance="structures"), config)
    e, t, m = training_rows(data)
    _, va = general_split(n, config)
    net = result.net
    with torch.no_grad():
        pred = net(torch.as_tensor(e[va]))
    want = balanced_validation(pred, net.standardise(t[va]), torch.as_tensor(m[va], dtype=torch.float32),
                               net.loss_weights(), _groups(e)[0][va])  # fmt: skip
    assert result.best_val_loss == pytest.approx(want, rel=1e-5)
