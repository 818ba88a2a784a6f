"""Probes of issue 20's general warm start that did not ship, kept runnable (docs/general-warm-start.md, "what
was tried"): per-structure fine-tunes of a whole model, a second stage for the multipliers, and two
inference-side changes, each screened against the shipped model on the first 200 + 200 tasks of seed 7.

    python -m eval.bench.general_probes finetune --data D ... --out out/ps_all --part all --lr 1e-4 --patience 30
    python -m eval.bench.general_probes finetune --data D ... --out out/ps_lora16 --part lora16  # a model folder
    python -m eval.bench.general_probes dual --data D ... --out out/dual.pt --noise 0.3      # stage 2, label x
    python -m eval.bench.general_probes screen --json out/s.json ps=per_structure:out/ps_all \\
        dual=dual:out/dual.pt gn=gauss_newton:1 half=scale:0.8

* `finetune`: per structure key (`training.general.heads.structure_keys`) with ≥ 5 validation rows, a copy of
  the base model trained on the structure's training rows (`--part` all: every weight; last: the decoders'
  last layers, as `--structure-heads`), kept where it lowers the structure's validation loss; one file per
  structure (a whole model each: not shippable, 1.2 MB each). `--part loraR`: rank-R updates of every layer, now
  the product's `training.general.train.fit_structure_updates` (`mol-env general train --structure-updates R`),
  written as one model folder (`--out`/general.pt; screen it with `dir:`).
* `dual`: an MLP (56 + 108 → 512 → 512 → 164) from the encoding and the first stage's x (both standardised) to
  the constraint multipliers, trained on the label x plus `--noise` standard deviations (`--input predicted`:
  the first stage's own x), early stopping on the validation rows fed the first stage's x.
* `screen` providers: a model folder (`dir:`), per-structure models (`per_structure:`), the shipped model with
  the second stage (`dual:`), with `k` Gauss–Newton steps of the predicted x toward its equality constraints
  (and the violated inequalities; minimum-norm, `gauss_newton:k`, `gauss_newton_eq:k` equalities only), or
  with its multipliers scaled (`scale:a`).

The split is `training.general.train.general_split` (seed 0), so no fine-tune selects on rows the base model
trained on.
"""

from __future__ import annotations

import argparse
import copy
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

SHIPPED = Path("training/pretrained/general")


def _rows(data_paths: Sequence[Path]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    from training.general.data import load_joined
    from training.general.train import general_split, training_rows
    from training.train import TrainConfig

    enc, targets, masks = training_rows(load_joined(list(data_paths)))
    return enc, targets, masks, *general_split(len(enc), TrainConfig())


def _base(folder: Path) -> Any:
    from training.general.guesser import GENERAL_FILE
    from training.general.model import load_general_checkpoint

    return load_general_checkpoint(folder / GENERAL_FILE)[0]


def _trainable(net: Any, part: str) -> list[nn.Parameter]:
    body = net.mlp
    if part == "all":
        return list(net.parameters())
    if part != "last":
        raise SystemExit(f"--part must be all, last or lora<rank>, got {part!r}")
    for p in net.parameters():
        p.requires_grad_(False)
    params = [*body.torso[-1].parameters(), *body.limb[-1].parameters()]
    for p in params:
        p.requires_grad_(True)
    return params


def _low_rank(args: argparse.Namespace, rank: int) -> None:
    """`finetune --part loraR`: the product's structure updates on the base model, one model folder."""
    from solvers.atomic import write_text_atomic
    from training.general.guesser import GENERAL_FILE
    from training.general.model import save_general_checkpoint
    from training.general.train import fit_structure_updates
    from training.general.updates import UpdatesConfig
    from training.owned_folder import OwnedFolder

    if args.out.resolve() == args.base.resolve():
        raise SystemExit(f"--out {args.out} is the --base folder: give another --out")
    folder = OwnedFolder(args.out, "general-model")  # a model folder, as `mol-env general train` writes it
    folder.check()
    with folder.locked():
        folder.claim()
        ckpt, info = folder.will_write(GENERAL_FILE), folder.will_write("report.json")
        enc, targets, masks, tr, va = _rows(args.data)
        config = UpdatesConfig(rank=rank, lr=args.lr, epochs=args.epochs, patience=args.patience)
        net, report = fit_structure_updates(_base(args.base), enc, targets, masks, tr, va, config)
        save_general_checkpoint(ckpt, net, extra={"structure_updates": report})
        write_text_atomic(info, json.dumps(report, indent=1))


def finetune(args: argparse.Namespace) -> None:
    """The `finetune` command (module docstring)."""
    from training.general.heads import key_name, structure_keys
    from training.general.model import masked_loss
    from training.general.train import validation_loss

    if args.part.startswith("lora") and args.part[4:].isdigit():
        return _low_rank(args, int(args.part[4:]))
    torch.manual_seed(0)
    enc, targets, masks, tr, va = _rows(args.data)
    net0 = _base(args.base)
    cfg, weights, keys = net0.config, net0.loss_weights(), structure_keys(enc)
    args.out.mkdir(parents=True, exist_ok=True)
    report = {}
    for key in sorted(set(keys[tr])):
        rows = {"tr": tr[keys[tr] == key], "va": va[keys[va] == key]}
        if len(rows["va"]) < 5:
            continue
        t = {n: (torch.as_tensor(enc[r]), net0.standardise(targets[r]), torch.as_tensor(masks[r], dtype=torch.float32))
             for n, r in rows.items()}  # fmt: skip
        net = copy.deepcopy(net0)
        opt = torch.optim.AdamW(_trainable(net, args.part), lr=args.lr, weight_decay=1e-5)
        with torch.no_grad():
            base = best = validation_loss(net0(t["va"][0]), t["va"][1], t["va"][2], weights, cfg)
        best_state, since = None, 0
        for _ in range(args.epochs):
            net.train()
            for b in torch.randperm(len(rows["tr"])).split(128):
                loss = masked_loss(net(t["tr"][0][b]), t["tr"][1][b], t["tr"][2][b], weights, cfg.loss, cfg.huber_delta)
                opt.zero_grad()
                loss.backward()
                opt.step()
            net.eval()
            with torch.no_grad():
                v = validation_loss(net(t["va"][0]), t["va"][1], t["va"][2], weights, cfg)
            best, best_state, since = (v, copy.deepcopy(net), 0) if v < best else (best, best_state, since + 1)
            if since >= args.patience:
                break
        report[key_name(key)] = {"train": len(rows["tr"]), "val": len(rows["va"]), "base": base, "best": best}
        print(key_name(key), report[key_name(key)], flush=True)
        if best_state is not None:
            torch.save(best_state.state_dict(), args.out / f"{key}.pt")
    (args.out / "report.json").write_text(json.dumps(report, indent=1))


class PerStructure:
    """net-like: each row predicted by its structure's fine-tuned model, else by the base."""

    def __init__(self, folder: Path, base: Path = SHIPPED) -> None:
        self.base, self.models = _base(base), {}
        for f in sorted(folder.glob("*.pt")):
            m = copy.deepcopy(self.base)
            m.load_state_dict(torch.load(f, weights_only=True))
            self.models[f.stem] = m.eval()

    def eval(self) -> PerStructure:
        return self

    def predict(self, encodings: np.ndarray) -> tuple[np.ndarray, ...]:
        from training.general.heads import structure_keys

        e = np.asarray(encodings)
        outs = [self.models.get(k, self.base).predict(e[i : i + 1]) for i, k in enumerate(structure_keys(e))]
        return (*(np.concatenate([o[j] for o in outs]) for j in range(3)), outs[0][3], outs[0][4])


class DualStage(nn.Module):
    """The second stage of `dual` (module docstring)."""

    def __init__(self, width: int = 512) -> None:
        super().__init__()
        from training.general.limbwise import UNIVERSAL

        self.nx = UNIVERSAL.n_x
        self.body = nn.Sequential(nn.Linear(56 + self.nx, width), nn.SiLU(), nn.Linear(width, width), nn.SiLU(),
                                  nn.Linear(width, UNIVERSAL.n_g))  # fmt: skip

    def forward(self, z_enc: torch.Tensor, z_x: torch.Tensor) -> torch.Tensor:
        return self.body(torch.cat([z_enc, z_x], 1))


def dual(args: argparse.Namespace) -> None:
    """The `dual` command (module docstring)."""
    from training.general.model import entry_loss, row_losses, trimmed_mean

    torch.manual_seed(0)
    enc, targets, masks, tr, va = _rows(args.data)
    net0 = _base(args.base)
    e = torch.as_tensor(enc)
    with torch.no_grad():
        y0, z_enc = net0(e), (e - net0.in_mean) / net0.in_std
    y, m = net0.standardise(targets), torch.as_tensor(masks, dtype=torch.float32)
    s2 = DualStage()
    nx = s2.nx
    zx = y0[:, :nx] if args.input == "predicted" else torch.where(m[:, :nx] > 0, y[:, :nx], y0[:, :nx])
    lam, lam_m, w = y[:, 2 * nx :], m[:, 2 * nx :], torch.ones(y.shape[1] - 2 * nx)
    opt = torch.optim.AdamW(s2.parameters(), lr=1e-3, weight_decay=1e-5)
    first = trimmed_mean(row_losses(y0[va, 2 * nx :], lam[va], lam_m[va], w), 0.02)
    best, best_state, since = float("inf"), None, 0
    for _ in range(args.epochs):
        s2.train()
        for b in torch.randperm(len(tr)).split(128):
            r = torch.as_tensor(tr)[b]
            err = entry_loss(s2(z_enc[r], zx[r] + args.noise * torch.randn_like(zx[r])), lam[r], "huber", 0.5)
            loss = (err * lam_m[r]).sum() / lam_m[r].sum()
            opt.zero_grad()
            loss.backward()
            opt.step()
        s2.eval()
        with torch.no_grad():
            v = trimmed_mean(row_losses(s2(z_enc[va], y0[va, :nx]), lam[va], lam_m[va], w), 0.02)
        best, best_state, since = (v, copy.deepcopy(s2.state_dict()), 0) if v < best else (best, best_state, since + 1)
        if since >= args.patience:
            break
    print(f"multiplier validation loss {best:.4f} (the first stage's {first:.4f})")
    torch.save(best_state, args.out)


class WithDual:
    """net-like: x from the base model, the constraint multipliers from a `DualStage`."""

    def __init__(self, path: Path, base: Path = SHIPPED) -> None:
        self.net0, self.s2 = _base(base), DualStage()
        self.s2.load_state_dict(torch.load(path, weights_only=True))
        self.s2.eval()

    def eval(self) -> WithDual:
        return self

    def predict(self, encodings: np.ndarray) -> tuple[np.ndarray, ...]:
        x, lam_x, _, tx, tg = self.net0.predict(encodings)
        n0, nx = self.net0, self.s2.nx
        with torch.no_grad():
            e = torch.as_tensor(np.asarray(encodings, dtype=np.float32))
            z = self.s2((e - n0.in_mean) / n0.in_std, n0(e)[:, :nx])
            lam_g = (z * n0.out_std[2 * nx :] + n0.out_mean[2 * nx :]).numpy().astype(float)
        return x, lam_x, lam_g, tx, tg


class Adjusted:
    """The shipped guesser's candidates, each changed by `fn(problem, task, guess)`."""

    source = "general"

    def __init__(self, fn: Any) -> None:
        from training.general.guesser import GENERAL_FILE, GeneralGuesser

        self.base, self.fn = GeneralGuesser.load(SHIPPED / GENERAL_FILE), fn

    def guesses(self, problem: Any, task: Any) -> list[Any]:
        return [self.fn(problem, task, g) for g in self.base.guesses(problem, task)]


def scaled(alpha: float) -> Adjusted:
    from solvers.starts import InitialGuess

    return Adjusted(lambda problem, task, g: InitialGuess(g.x, g.lam_g * alpha, g.lam_x * alpha, g.source))


def gauss_newton(steps: int, inequalities: bool = True) -> Adjusted:
    import casadi as ca

    from mol_env.projection import project_vector
    from solvers.starts import InitialGuess

    jac: dict[int, Any] = {}

    def fn(problem: Any, task: Any, g: Any) -> Any:
        nlp = problem.stages[-1].nlp
        if id(nlp) not in jac:
            jac[id(nlp)] = ca.Function("gj", [nlp.w, nlp.p], [nlp.g, ca.jacobian(nlp.g, nlp.w)])
        p, x = problem.parameters(task), np.asarray(g.x, float).copy()
        lbg, ubg = np.asarray(nlp.lbg, float), np.asarray(nlp.ubg, float)
        for _ in range(steps):
            gv, jm = (np.asarray(v) for v in jac[id(nlp)](x, p))
            gv = gv.ravel()
            r = np.where(gv < lbg, gv - lbg, np.where(gv > ubg, gv - ubg, 0.0))
            rows = (lbg == ubg) | ((r != 0) & inequalities)
            jr = jm[rows]
            x = np.clip(x - jr.T @ np.linalg.solve(jr @ jr.T + 1e-8 * np.eye(len(jr)), r[rows]), nlp.lbx, nlp.ubx)
            x = project_vector(x, nlp.variables)
        return InitialGuess(x, g.lam_g, g.lam_x, g.source)

    return Adjusted(fn)


def provider(spec: str) -> Any:
    """A screen provider of `spec` (module docstring)."""
    from eval.bench.general_models import provider as folder_provider
    from training.general.guesser import GeneralGuesser

    kind, arg = spec.split(":", 1)
    makers = {
        "dir": lambda: folder_provider(arg),
        "per_structure": lambda: GeneralGuesser(PerStructure(Path(arg))),  # type: ignore[arg-type]
        "dual": lambda: GeneralGuesser(WithDual(Path(arg))),  # type: ignore[arg-type]
        "scale": lambda: scaled(float(arg)),
        "gauss_newton": lambda: gauss_newton(int(arg)),
        "gauss_newton_eq": lambda: gauss_newton(int(arg), inequalities=False),
    }
    if kind not in makers:
        raise SystemExit(f"unknown provider kind {kind!r}; one of {sorted(makers)}")
    return makers[kind]()


def screen(args: argparse.Namespace) -> None:
    """The `screen` command: `eval.bench.general_models`'s screen with these providers."""
    from eval.bench.general_models import paired
    from eval.evaluate.general import evaluate_general, format_general

    specs = dict(s.split("=", 1) for s in args.methods)
    methods = {"shipped": provider(f"dir:{SHIPPED}")} | {n: provider(s) for n, s in specs.items()}
    splits = ["general_train", "general_held_out"]
    summary = evaluate_general(methods, 1, 7, splits, reference_starts=0, workers=1, n_general=args.n_general)
    print(format_general(summary))
    summary["paired"] = {}
    for split in splits:
        recs = [r for r in summary["records"] if r["split"] == split]
        for name in specs:
            p = summary["paired"][f"{split}/{name}"] = paired(recs, name, "shipped")
            print(split, name, {k: p[k] for k in ("median", "base_median", "mean", "base_mean", "fewer", "more")})
    if args.json:
        from solvers.atomic import write_text_atomic

        write_text_atomic(args.json, json.dumps(summary, indent=1))


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    for name in ("finetune", "dual"):
        p = sub.add_parser(name)
        p.add_argument("--data", type=Path, action="append", required=True)
        p.add_argument("--base", type=Path, default=SHIPPED, help="the base model folder")
        p.add_argument("--out", type=Path, required=True)
        p.add_argument("--epochs", type=int, default=600 if name == "finetune" else 400)
        p.add_argument("--patience", type=int, default=50 if name == "finetune" else 40)
    sub.choices["finetune"].add_argument("--part", default="all", help="all, last or lora<rank>")
    sub.choices["finetune"].add_argument("--lr", type=float, default=1e-3)
    sub.choices["dual"].add_argument("--noise", type=float, default=0.3)
    sub.choices["dual"].add_argument("--input", default="label", help="label (+ noise) or predicted x")
    p = sub.add_parser("screen")
    p.add_argument("methods", nargs="+", help="name=kind:arg")
    p.add_argument("--n-general", type=int, default=200)
    p.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    {"finetune": finetune, "dual": dual, "screen": screen}[args.command](args)


if __name__ == "__main__":
    main()
