"""Saving and loading a trained warm-start policy: SB3's zip plus a JSON sidecar that is checked on load.

    save_policy(model, "model_rl/", meta)          # model_rl/policy.zip + model_rl/policy.json
    model, sidecar = load_policy("model_rl/")      # PolicyMismatchError on any mismatch

The sidecar (schema `SIDECAR_SCHEMA`) holds the training config, the families, the algorithm, the spaces'
sizes, the encoding version (`mol_env.encoding.ENCODING_VERSION`), the robot's name, the package versions
(mol_env, torch, stable-baselines3, gymnasium, casadi) and the SHA-256 of the zip. Loading refuses a sidecar
that is missing or malformed, another schema, encoding version, robot or space size, a zip whose SHA-256
differs (altered or swapped), and, with `check_versions=True`, a package whose major.minor version differs.

Safety: loading unpickles nothing. The model is rebuilt from the sidecar's config on a spaces-only env, and only
the zip's PyTorch state dicts are read, through SB3's `set_parameters` (`torch.load(weights_only=True)`); the
zip's "data" entry, which SB3 writes with cloudpickle, is never read. `stable_baselines3.PPO.load(zip)` would
unpickle it: use that only on files you trust.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import json
import pickle
import zipfile
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from mol_env.encoding import ENCODING_VERSION, OBS_SIZE
from solvers.atomic import atomic_path, write_text_atomic
from solvers.jsonio import dumps_strict, read_json
from training.errors import PolicyMismatchError, RLConfigError
from training.rl.env import POSTURE_ACTION_SIZE, action_space, box_action_space, observation_space

SIDECAR_SCHEMA = "mol_env.rl_policy/1"
POLICY_FILE = "policy.zip"
SIDECAR_FILE = "policy.json"
VERSIONED = ("mol_env", "torch", "stable-baselines3", "gymnasium", "casadi")
ALGOS = ("ppo", "sac")


def package_versions() -> dict[str, str]:
    """The installed versions of the packages a saved policy depends on ("unknown" when not installed)."""
    out = {}
    for dist in VERSIONED:
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[dist] = "unknown"
    return out


def sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def algorithm_class(algo: str) -> Any:
    """SB3's class for "ppo" or "sac"."""
    from stable_baselines3 import PPO, SAC

    if algo not in ALGOS:
        raise RLConfigError(f"algo must be one of {list(ALGOS)}, got {algo!r}")
    return PPO if algo == "ppo" else SAC


def algorithm_kwargs(algo: str, settings: dict[str, Any]) -> dict[str, Any]:
    """The SB3 constructor arguments of `algo` for the training settings (`training.rl.RLSettings` as a dict).
    γ = 0: an episode is one step, so the return is the reward."""
    policy_kwargs = {"net_arch": list(settings["net_arch"]), "log_std_init": float(settings["log_std_init"])}
    common = {"learning_rate": settings["learning_rate"], "gamma": 0.0, "policy_kwargs": policy_kwargs}
    if algo == "ppo":
        return {
            **common,
            "n_steps": settings["n_steps"],
            "batch_size": settings["batch_size"],
            "n_epochs": settings["n_epochs"],
            "gae_lambda": 0.0,
            "ent_coef": settings["ent_coef"],
        }
    return {
        **common,
        "batch_size": settings["batch_size"],
        "buffer_size": settings["buffer_size"],
        "learning_starts": settings["learning_starts"],
        "train_freq": 1,
        "gradient_steps": 1,
    }


def save_policy(model: Any, out_dir: str | Path, meta: dict[str, Any]) -> tuple[Path, Path]:
    """Write `out_dir`/policy.zip (SB3's `save`) and its sidecar policy.json (atomically, zip first); `meta`
    holds "algo", "families", "robot", "config" and anything else to record. Returns both paths."""
    out = Path(out_dir)
    zip_path, side_path = out / POLICY_FILE, out / SIDECAR_FILE
    with atomic_path(zip_path) as tmp:
        model.save(tmp)
    sidecar = {
        "schema": SIDECAR_SCHEMA,
        "action": "posture",
        **meta,
        "encoding_version": ENCODING_VERSION,
        "observation_size": OBS_SIZE,
        "action_size": int(model.action_space.shape[0]),
        "versions": package_versions(),
        "policy_sha256": sha256_file(zip_path),
    }
    write_text_atomic(side_path, dumps_strict(sidecar, indent=2))
    return zip_path, side_path


POLICY_FOLDER_FILES = (POLICY_FILE, SIDECAR_FILE, "curve.json", "curve.png", "compare.json")  # what train-rl writes


def policy_folder(out_dir: str | Path) -> Any:
    """The output folder of `mol-env train-rl` as it owns it (`training.owned_folder`): a folder of an earlier
    version is recognised by its sidecar's schema."""
    from training.owned_folder import OwnedFolder

    def legacy(folder: Path) -> list[str] | None:
        try:
            doc = json.loads((folder / SIDECAR_FILE).read_text())
        except (OSError, UnicodeDecodeError, ValueError):
            return None
        return list(POLICY_FOLDER_FILES) if isinstance(doc, dict) and doc.get("schema") == SIDECAR_SCHEMA else None

    return OwnedFolder(out_dir, "policy", legacy=legacy)


def _major_minor(version: str) -> str:
    return ".".join(version.split("+")[0].split(".")[:2])


def read_sidecar(model_dir: str | Path, robot_name: str | None = None, check_versions: bool = True) -> dict[str, Any]:
    """The checked sidecar of the policy in `model_dir` (module docstring); raises `PolicyMismatchError`."""
    d = Path(model_dir)
    side_path, zip_path = d / SIDECAR_FILE, d / POLICY_FILE
    if not zip_path.is_file():
        raise PolicyMismatchError(f"{zip_path} is missing: give the folder that `mol-env train-rl --out` wrote")
    side = read_json(side_path, "policy sidecar", PolicyMismatchError)
    need = ("schema", "algo", "families", "robot", "config", "encoding_version", "observation_size", "action_size")
    if not isinstance(side, dict):
        raise PolicyMismatchError(f"policy sidecar {side_path} is malformed (not a JSON object)")
    if missing := [k for k in (*need, "versions", "policy_sha256") if k not in side]:
        raise PolicyMismatchError(f"policy sidecar {side_path} is malformed (missing {', '.join(missing)})")
    if not isinstance(side["versions"], dict) or not isinstance(side["config"], dict):
        raise PolicyMismatchError(f"policy sidecar {side_path} is malformed (versions and config must be objects)")
    action = side.get("action", "posture")  # a sidecar of before the residual and full actions: posture
    if action not in ("posture", "residual", "full"):
        raise PolicyMismatchError(f"policy {d}: unknown action {action!r} (expected posture, residual or full)")
    expected = {
        "schema": SIDECAR_SCHEMA,
        "encoding_version": ENCODING_VERSION,
        "observation_size": OBS_SIZE,
        "action_size": side["action_size"] if action == "full" else POSTURE_ACTION_SIZE,
    }
    if not isinstance(side["action_size"], int) or side["action_size"] < 1:
        raise PolicyMismatchError(f"policy {d}: action_size must be a positive integer, got {side['action_size']!r}")
    if robot_name is not None:
        expected["robot"] = robot_name
    for key, want in expected.items():
        if side[key] != want:
            raise PolicyMismatchError(
                f"policy {d}: {key} is {side[key]!r}, this code needs {want!r}; retrain it with `mol-env train-rl`"
            )
    if side["algo"] not in ALGOS:
        raise PolicyMismatchError(f"policy {d}: unknown algo {side['algo']!r} (expected one of {list(ALGOS)})")
    if sha256_file(zip_path) != side["policy_sha256"]:
        raise PolicyMismatchError(f"policy {d}: {POLICY_FILE} does not match its sidecar (SHA-256 differs)")
    if check_versions:
        here, saved = package_versions(), side["versions"]
        bad = [
            f"{k} {saved.get(k)} (installed {v})"
            for k, v in here.items()
            if not isinstance(saved.get(k), str) or _major_minor(saved[k]) != _major_minor(v)
        ]
        if bad:
            raise PolicyMismatchError(
                f"policy {d} was saved with other package versions: {', '.join(bad)}; retrain it, or load with "
                "check_versions=False"
            )
    return side


class _SpacesEnv(gym.Env):
    """An env that only has WarmStart-v0's spaces (`action_size` numbers of action, default the posture
    action's): SB3 needs one to build a model for loading."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}

    def __init__(self, action_size: int = POSTURE_ACTION_SIZE) -> None:
        self.observation_space = observation_space()
        self.action_space = action_space() if action_size == POSTURE_ACTION_SIZE else box_action_space(action_size)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        return np.zeros(OBS_SIZE, np.float32), {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        return np.zeros(OBS_SIZE, np.float32), 0.0, True, False, {}


def load_policy(
    model_dir: str | Path, robot_name: str | None = None, check_versions: bool = True
) -> tuple[Any, dict[str, Any]]:
    """(SB3 model on CPU, checked sidecar) of the policy in `model_dir`, without unpickling (module docstring)."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    side = read_sidecar(model_dir, robot_name, check_versions)
    algo = side["algo"]
    try:
        kwargs = algorithm_kwargs(algo, side["config"]["settings"])
        spaces_env = DummyVecEnv([functools.partial(_SpacesEnv, int(side["action_size"]))])
        model = algorithm_class(algo)("MlpPolicy", spaces_env, device="cpu", verbose=0, **kwargs)
        model.set_parameters(str(Path(model_dir) / POLICY_FILE), exact_match=True, device="cpu")
    except (KeyError, TypeError, ValueError, RuntimeError) as exc:
        raise PolicyMismatchError(f"policy {model_dir} does not load into its recorded config: {exc}") from None
    except (pickle.UnpicklingError, zipfile.BadZipFile, EOFError, OSError) as exc:  # refused, nothing ran
        first = (str(exc).splitlines() or [""])[0][:160]
        raise PolicyMismatchError(
            f"policy {model_dir}: {POLICY_FILE} holds a file that is not plain tensors ({type(exc).__name__}: "
            f"{first}); it was not loaded (nothing in it ran); retrain it with `mol-env train-rl`"
        ) from None
    return model, side


PLAIN_POLICIES = {  # SB3's policy module (as a plain zip's "data" names it) -> the algorithm that rebuilds it
    "stable_baselines3.common.policies": "ppo",  # ActorCriticPolicy: PPO and A2C
    "stable_baselines3.sac.policies": "sac",
}


def _plain(value: Any) -> bool:
    """Whether a "data" entry is plain JSON (not one of SB3's cloudpickled ":serialized:" objects)."""
    if isinstance(value, dict):
        return ":serialized:" not in value and all(_plain(v) for v in value.values())
    if isinstance(value, list):
        return all(_plain(v) for v in value)
    return True


def load_plain_zip(path: str | Path) -> Any:
    """The SB3 model of a plain `model.save()` zip (PPO, A2C or SAC with an MLP policy), on CPU, without
    unpickling: the algorithm, the spaces' shapes and the plain `policy_kwargs` are read from the zip's "data"
    JSON as text (its cloudpickled entries are never decoded), the model is rebuilt on a spaces-only env and the
    state dicts are loaded with `set_parameters`. `PolicyMismatchError` for another algorithm, a policy_kwargs
    entry that only a pickle holds (e.g. `activation_fn`), or an observation that is not WarmStart-v0's."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    p = Path(path)
    try:
        with zipfile.ZipFile(p) as z:
            data = json.loads(z.read("data").decode())
    except (OSError, KeyError, zipfile.BadZipFile, UnicodeDecodeError, ValueError) as exc:
        raise PolicyMismatchError(f"{p} is not an SB3 model zip with a JSON 'data' entry ({exc})") from None
    module = data.get("policy_class", {}).get("__module__") if isinstance(data.get("policy_class"), dict) else None
    if module not in PLAIN_POLICIES:
        raise PolicyMismatchError(
            f"{p}: policy module {module!r} is not one of {sorted(PLAIN_POLICIES)} (PPO, A2C, SAC)"
        )
    kwargs = data.get("policy_kwargs") or {}
    if not isinstance(kwargs, dict) or not _plain(kwargs):
        raise PolicyMismatchError(
            f"{p}: its policy_kwargs hold pickled objects (e.g. activation_fn) that are not read without unpickling; "
            "save a policy with plain net_arch and log_std_init, or train it with `mol-env train-rl`"
        )
    try:
        obs_shape = [int(n) for n in data["observation_space"]["_shape"]]
        act_shape = [int(n) for n in data["action_space"]["_shape"]]
    except (KeyError, TypeError, ValueError):
        raise PolicyMismatchError(f"{p}: its 'data' has no readable observation and action shapes") from None
    if obs_shape != [OBS_SIZE] or len(act_shape) != 1:
        raise PolicyMismatchError(
            f"{p}: observation shape {obs_shape} and action shape {act_shape}; WarmStart-v0 has ({OBS_SIZE},) and (n,)"
        )
    algo = PLAIN_POLICIES[module]
    spaces_env = DummyVecEnv([functools.partial(_SpacesEnv, int(act_shape[0]))])
    try:
        model = algorithm_class(algo)("MlpPolicy", spaces_env, device="cpu", verbose=0, policy_kwargs=kwargs)
        model.set_parameters(str(p), exact_match=True, device="cpu")
    except (KeyError, TypeError, ValueError, RuntimeError) as exc:
        raise PolicyMismatchError(f"{p} does not load as an {algo.upper()} MlpPolicy: {exc}") from None
    except (pickle.UnpicklingError, EOFError, OSError) as exc:  # refused, nothing ran
        raise PolicyMismatchError(f"{p} holds a file that is not plain tensors ({type(exc).__name__})") from None
    return model
