"""The deployable DDPG artefact: a folder with ``actor.pt`` and ``metadata.json``.

- ``actor.pt``: ``torch.save`` of the state_dict of :class:`ddpg_policy.policy.JerkActor` (plain tensors).
- ``metadata.json``: the observation spec and scaling (``ObservationSpec.as_dict()``), the action limits, the
  network shape, the traffic model, algorithm, training config, seed, steps trained, code revision and the sha256
  of ``actor.pt``.

:func:`export_artefact` converts a trained stable-baselines3 DDPG/TD3/SAC model (duck-typed: this module never
imports SB3). :func:`load_policy` needs torch alone and checks everything it can, raising :class:`ArtefactError`
with a message that names the problem.
"""
from __future__ import annotations

import datetime as _dt
import json
import math
import os
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from merge_world.observation import PAPER_SPEC, ObservationSpec
from merge_world.provenance import code_revision, sha256_file

from .policy import JerkActor, TorchPolicy

FORMAT = "merge-stack/ddpg-jerk-actor"
FORMAT_VERSION = 1
ACTOR_FILE = "actor.pt"
META_FILE = "metadata.json"


class ArtefactError(RuntimeError):
    """The artefact folder is missing, incomplete, corrupted or does not match what the caller expects."""


# ---------------------------------------------------------------------------------------------------- SB3 -> torch
def actor_from_sb3(model: Any) -> JerkActor:
    """Copy the deterministic actor of an SB3 DDPG/TD3/SAC model into a :class:`JerkActor` (exact same math)."""
    policy = getattr(model, "policy", None)
    actor = getattr(model, "actor", None)
    if actor is None:
        actor = getattr(policy, "actor", None)
    if actor is None:
        raise ArtefactError(f"{type(model).__name__} has no actor: expected an SB3 DDPG, TD3 or SAC model")
    obs_shape = tuple(model.observation_space.shape)
    act_space = model.action_space
    if len(obs_shape) != 1 or tuple(act_space.shape) != (1,):
        raise ArtefactError(f"expected a flat observation and a 1-d action, got {obs_shape} and {act_space.shape}")
    extractor = getattr(actor, "features_extractor", None)
    if extractor is not None and type(extractor).__name__ != "FlattenExtractor":
        raise ArtefactError(f"unsupported features extractor {type(extractor).__name__} (only FlattenExtractor)")
    if getattr(actor, "use_sde", False):
        raise ArtefactError("SAC with gSDE is not supported: its deterministic action is not tanh(mu)")

    if hasattr(actor, "latent_pi"):            # SAC: latent_pi (Linear/ReLU...) then mu (Linear), action tanh(mu)
        modules = list(actor.latent_pi) + [actor.mu, nn.Tanh()]
    else:                                       # DDPG/TD3: mu = Sequential(Linear, ReLU, ..., Linear, Tanh)
        modules = list(actor.mu)
    linears = [m for m in modules if isinstance(m, nn.Linear)]
    expected_kinds = ["Linear", "ReLU"] * (len(linears) - 1) + ["Linear", "Tanh"]
    kinds = [type(m).__name__ for m in modules]
    if kinds != expected_kinds:
        raise ArtefactError(f"unsupported actor layout {kinds}; expected {expected_kinds} (net_arch with ReLU)")
    low, high = float(act_space.low[0]), float(act_space.high[0])
    out = JerkActor(obs_size=obs_shape[0], hidden_sizes=[m.out_features for m in linears[:-1]],
                    jerk_min=low, jerk_max=high)
    with torch.no_grad():
        for dst, src in zip(out.layers, linears):
            if dst.weight.shape != src.weight.shape:
                raise ArtefactError(f"layer shape {tuple(src.weight.shape)} != {tuple(dst.weight.shape)}")
            dst.weight.copy_(src.weight.detach().cpu())
            dst.bias.copy_(src.bias.detach().cpu())
    return out.eval()


def policy_from_sb3(model: Any, spec: ObservationSpec = PAPER_SPEC) -> TorchPolicy:
    """In-memory TorchPolicy of an SB3 model's current actor (used for evaluation during training)."""
    return TorchPolicy(actor_from_sb3(model), spec, {"algorithm": type(model).__name__.lower()})


# ---------------------------------------------------------------------------------------------------- writing
def export_artefact(sb3_model: Any, directory: str | os.PathLike, meta: dict | None = None) -> Path:
    """Write ``actor.pt`` + ``metadata.json`` for an SB3 model. ``meta`` adds/overrides metadata fields, e.g.
    traffic_model, algorithm, seed, steps_trained, train_config, observation_spec (ObservationSpec or dict)."""
    meta = dict(meta or {})
    meta.setdefault("algorithm", type(sb3_model).__name__.lower())
    meta.setdefault("steps_trained", int(getattr(sb3_model, "num_timesteps", 0)))
    return write_artefact(actor_from_sb3(sb3_model), directory, meta)


def write_artefact(actor: JerkActor, directory: str | os.PathLike, meta: dict | None = None) -> Path:
    meta = dict(meta or {})
    spec = meta.pop("observation_spec", PAPER_SPEC)
    spec_dict = spec.as_dict() if isinstance(spec, ObservationSpec) else dict(spec)
    if spec_dict.get("size") != actor.obs_size:
        raise ArtefactError(f"observation spec size {spec_dict.get('size')} != actor input size {actor.obs_size}")
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    actor_path = directory / ACTOR_FILE
    tmp = actor_path.with_suffix(".pt.tmp")
    torch.save({k: v.detach().cpu().clone() for k, v in actor.state_dict().items()}, tmp)
    os.replace(tmp, actor_path)
    metadata = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "observation_spec": spec_dict,
        "action": {"name": "jerk", "units": "m/s^3", "size": 1, "low": actor.jerk_min, "high": actor.jerk_max},
        "network": {"obs_size": actor.obs_size, "hidden_sizes": list(actor.hidden_sizes), "activation": "relu",
                    "output": "tanh, mapped to low + (tanh + 1) / 2 * (high - low)"},
        "algorithm": meta.pop("algorithm", "unknown"),
        "traffic_model": meta.pop("traffic_model", "unknown"),
        "seed": meta.pop("seed", None),
        "steps_trained": meta.pop("steps_trained", None),
        "train_config": meta.pop("train_config", {}),
        "code_revision": meta.pop("code_revision", None) or code_revision(),
        "created_utc": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "torch_version": torch.__version__,
        **meta,
        "actor_sha256": sha256_file(actor_path),
    }
    meta_path = directory / META_FILE
    tmp = meta_path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(jsonable(metadata), indent=2, sort_keys=False) + "\n")
    os.replace(tmp, meta_path)
    return directory


def jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(float(x)) else None
    if isinstance(x, Path):
        return str(x)
    return x


# ---------------------------------------------------------------------------------------------------- loading
def read_metadata(directory: str | os.PathLike) -> dict:
    directory = Path(directory)
    if not directory.exists():
        raise ArtefactError(f"artefact folder not found: {directory}")
    if not directory.is_dir():
        raise ArtefactError(f"artefact path is not a folder: {directory}")
    meta_path = directory / META_FILE
    if not meta_path.is_file():
        raise ArtefactError(f"artefact {directory} is missing {META_FILE}")
    try:
        meta = json.loads(meta_path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ArtefactError(f"{meta_path}: not valid JSON ({exc})") from exc
    if not isinstance(meta, dict):
        raise ArtefactError(f"{meta_path}: expected a JSON object")
    if meta.get("format") != FORMAT:
        raise ArtefactError(f"{meta_path}: format is {meta.get('format')!r}, expected {FORMAT!r}")
    if meta.get("format_version") != FORMAT_VERSION:
        raise ArtefactError(f"{meta_path}: format_version {meta.get('format_version')!r} is not supported "
                            f"(this code reads {FORMAT_VERSION})")
    for key in ("observation_spec", "action", "network", "actor_sha256"):
        if key not in meta:
            raise ArtefactError(f"{meta_path}: missing field {key!r}")
    return meta


def check_spec(artefact_spec: dict, expected: ObservationSpec, where: str = "artefact") -> None:
    """Raise ArtefactError naming the first field where the artefact's observation spec differs from ``expected``."""
    want = expected.as_dict()
    for name in list(want) + [k for k in artefact_spec if k not in want]:
        if name not in artefact_spec:
            raise ArtefactError(f"{where}: observation spec has no field {name!r} (expected {want[name]!r})")
        if name not in want:
            raise ArtefactError(f"{where}: observation spec has unknown field {name!r}")
        a, b = artefact_spec[name], want[name]
        same = (math.isclose(float(a), float(b), rel_tol=1e-12, abs_tol=0.0)
                if isinstance(b, float) and isinstance(a, (int, float)) else a == b)
        if not same:
            raise ArtefactError(f"{where}: observation spec differs in field {name!r}: artefact has {a!r}, "
                                f"expected {b!r}")


def _spec_from_dict(d: dict, where: str) -> ObservationSpec:
    known = {f.name for f in fields(ObservationSpec)}
    unknown = sorted(set(d) - known)
    if unknown:
        raise ArtefactError(f"{where}: observation spec has unknown field(s) {', '.join(unknown)}")
    try:
        return ObservationSpec(**d)
    except (TypeError, ValueError) as exc:
        raise ArtefactError(f"{where}: bad observation spec ({exc})") from exc


def load_policy(directory: str | os.PathLike, expected_spec: ObservationSpec | None = PAPER_SPEC) -> TorchPolicy:
    """Load and verify an artefact folder; ``expected_spec=None`` accepts the artefact's own spec."""
    directory = Path(directory)
    meta = read_metadata(directory)
    where = str(directory)
    actor_path = directory / ACTOR_FILE
    if not actor_path.is_file():
        raise ArtefactError(f"artefact {directory} is missing {ACTOR_FILE}")
    digest = sha256_file(actor_path)
    if digest != meta["actor_sha256"]:
        raise ArtefactError(f"{actor_path}: sha256 mismatch (file {digest[:16]}..., metadata.json records "
                            f"{str(meta['actor_sha256'])[:16]}...): the file is corrupted or was replaced")
    spec_dict = meta["observation_spec"]
    if not isinstance(spec_dict, dict):
        raise ArtefactError(f"{where}: observation_spec must be an object")
    if expected_spec is not None:
        check_spec(spec_dict, expected_spec, where)
    spec = _spec_from_dict(spec_dict, where)

    action, network = meta["action"], meta["network"]
    try:
        low, high = float(action["low"]), float(action["high"])
        hidden = [int(h) for h in network["hidden_sizes"]]
        obs_size = int(network.get("obs_size", spec.size))
    except (KeyError, TypeError, ValueError) as exc:
        raise ArtefactError(f"{where}: metadata.json action/network fields are malformed ({exc!r})") from exc
    if not (math.isfinite(low) and math.isfinite(high) and low < high):
        raise ArtefactError(f"{where}: action limits must be finite with low < high, got [{low}, {high}]")
    if int(action.get("size", 1)) != 1:
        raise ArtefactError(f"{where}: action size {action.get('size')} is not supported (1 jerk)")
    if obs_size != spec.size:
        raise ArtefactError(f"{where}: network input size {obs_size} != observation spec size {spec.size}")

    try:
        state = torch.load(actor_path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - any unpickling failure is a bad artefact
        raise ArtefactError(f"{actor_path}: cannot be read as a torch state_dict ({exc})") from exc
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise ArtefactError(f"{actor_path}: expected a state_dict of tensors")
    actor = JerkActor(obs_size=obs_size, hidden_sizes=hidden, jerk_min=low, jerk_max=high)
    expected = actor.expected_shapes()
    missing = [k for k in expected if k not in state]
    unexpected = [k for k in state if k not in expected]
    if missing or unexpected:
        raise ArtefactError(f"{actor_path}: state_dict keys do not match the network in metadata.json "
                            f"(missing {missing}, unexpected {unexpected})")
    for k, shape in expected.items():
        if tuple(state[k].shape) != shape:
            raise ArtefactError(f"{actor_path}: {k} has shape {tuple(state[k].shape)}, expected {shape} "
                                f"(obs {obs_size}, hidden {hidden})")
        if not torch.isfinite(state[k]).all():
            raise ArtefactError(f"{actor_path}: {k} contains non-finite values")
    actor.load_state_dict({k: v.float() for k, v in state.items()})
    return TorchPolicy(actor, spec, meta)
