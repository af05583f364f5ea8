"""A shipped or trained policy on disk: the actor's weights plus a metadata JSON.

``NAME.safetensors`` holds the SAC actor's weights for deployment (read into numpy without
torch, :mod:`v2gctl.rl.actor`); ``NAME.pt`` the same weights as a torch ``state_dict`` (a few
hundred kB; no critics, optimiser or replay buffer), for torch users and for runs written
before the ``.safetensors`` copy existed (their loading needs torch). ``NAME.json`` says what
the policy was trained for (feeder, hubs and ratings, the observation function and its node
layout, the reward), how (steps, seed, hyperparameters, torch threads, library versions) and
the command that reproduces it. Loading a policy for a different feeder, hub set or node layout
fails with a :class:`~v2gctl.errors.ConfigError`, except for a shared-weights policy (metadata
``actor`` ``shared``, :mod:`v2gctl.rl.shared_actor`): its actor maps one hub's row of local
features (``hub_features``) to that hub's action, so it runs on any feeder and hub set."""

from __future__ import annotations

import json
import platform
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from v2gctl.errors import ConfigError
from v2gctl.outputs import write_json
from v2gctl.resources import user_path
from v2gctl.rl.actor import NumpyActor, read_weights
from v2gctl.rl.observations import OBSERVATION_BOUNDS, get_observation

FORMAT = "v2gctl-sac-policy/1"
#: The deployable copy of the actor's weights, next to the ``.pt`` and the ``.json``.
DEPLOY_SUFFIX = ".safetensors"


def library_versions() -> dict[str, str]:
    """Versions of everything that decides a policy's weights."""
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for dist in ("v2gctl", "torch", "stable-baselines3", "gymnasium", "numpy", "opendssdirect.py"):
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            out[dist] = "not installed"
    return out


def save_policy(model: Any, path: Path, metadata: Mapping[str, Any]) -> tuple[Path, Path]:
    """Write ``path.pt`` and ``path.safetensors`` (actor weights) and ``path.json`` (metadata)
    for a trained SAC model."""
    import io

    import torch

    from v2gctl.outputs import atomic_write_bytes
    from v2gctl.rl.actor import write_weights

    weights, meta_path = path.with_suffix(".pt"), path.with_suffix(".json")
    state = model.policy.actor.state_dict()
    buffer = io.BytesIO()
    torch.save(state, buffer)
    atomic_write_bytes(weights, buffer.getvalue())
    write_weights(path.with_suffix(DEPLOY_SUFFIX), {k: v.cpu().numpy() for k, v in state.items()})
    write_json(meta_path, {"format": FORMAT, **_weight_names(path), **metadata})
    return weights, meta_path


def _weight_names(stem: Path) -> dict[str, str]:
    """The metadata fields naming a policy's two weight files."""
    return {
        "weights": stem.with_suffix(".pt").name,
        "actor_weights": stem.with_suffix(DEPLOY_SUFFIX).name,
    }


def copy_policy(source: str | Path, dest: str | Path) -> Path:
    """Copy a policy (``.pt``, ``.safetensors`` + ``.json``) to ``dest`` (a stem), e.g. into
    ``policies/``; a ``.safetensors`` copy is made from the ``.pt`` where the source has none."""
    meta = read_metadata(source)
    dest = user_path(dest)
    src = user_path(source)
    from v2gctl.outputs import atomic_write_bytes
    from v2gctl.rl.actor import read_weights, write_weights

    atomic_write_bytes(dest.with_suffix(".pt"), src.with_suffix(".pt").read_bytes())
    write_weights(dest.with_suffix(DEPLOY_SUFFIX), read_weights(_weights_file(src)))
    write_json(dest.with_suffix(".json"), {**meta, **_weight_names(dest)})
    return dest.with_suffix(".json")


def _weights_file(path: Path) -> Path:
    """The file the actor is read from: the ``.safetensors`` next to the metadata, else the
    ``.pt`` (a run written before the ``.safetensors`` copy existed)."""
    deploy = path.with_suffix(DEPLOY_SUFFIX)
    return deploy if deploy.is_file() else path.with_suffix(".pt")


def read_metadata(path: str | Path) -> dict[str, Any]:
    """The metadata of a policy given as its ``.json`` or ``.pt`` path."""
    meta_path = user_path(path).with_suffix(".json")
    if not meta_path.is_file():
        raise ConfigError(f"policy metadata {meta_path} does not exist")
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"policy metadata {meta_path} cannot be read ({exc})") from None
    except json.JSONDecodeError as exc:
        raise ConfigError(f"policy metadata {meta_path} is not valid JSON: {exc}") from None
    if not isinstance(meta, dict):
        raise ConfigError(f"policy metadata {meta_path} is not a JSON object")
    if meta.get("format") != FORMAT:
        raise ConfigError(
            f"policy metadata {meta_path} has format {meta.get('format')!r}; expected {FORMAT!r}"
        )
    _check_fields(meta, meta_path)
    return meta


def is_shared(meta: dict[str, Any]) -> bool:
    """Whether the policy is a shared-weights one (metadata ``actor`` ``shared``): one network
    for every hub's row of local features, so it fits any feeder and hub set."""
    return meta.get("actor") == "shared"


def _check_fields(meta: dict[str, Any], where: Path) -> None:
    """The fields :func:`load_policy` and :func:`check_compatible` rely on, with their types."""

    def fail(key: str, valid: str) -> ConfigError:
        shown = repr(meta[key])[:60] if key in meta else "missing"
        return ConfigError(f"policy metadata {where}: {key} is {shown}; expected {valid}")

    def names(value: Any) -> bool:
        return isinstance(value, list) and bool(value) and all(isinstance(v, str) for v in value)

    def positive_int(value: Any) -> bool:
        return isinstance(value, int) and not isinstance(value, bool) and value >= 1

    if not isinstance(meta.get("feeder_master"), str) or not meta["feeder_master"]:
        raise fail("feeder_master", "the feeder's master file name")
    if not names(meta.get("hubs")):
        raise fail("hubs", "a list of bus names")
    if not names(meta.get("node_names")):
        raise fail("node_names", "a list of node names")
    if (
        not isinstance(meta.get("observation"), str)
        or meta["observation"] not in OBSERVATION_BOUNDS
    ):
        raise fail("observation", "one of " + ", ".join(sorted(OBSERVATION_BOUNDS)))
    if not positive_int(meta.get("observation_size")):
        raise fail("observation_size", "a positive integer")
    if meta.get("actor", "mlp") not in ("mlp", "shared"):
        raise fail("actor", "mlp or shared")
    if is_shared(meta) and not names(meta.get("hub_features")):
        raise fail("hub_features", "a list of feature names")
    arch = meta.get("hyperparameters", {})
    arch = arch.get("net_arch") if isinstance(arch, dict) else None
    if not (isinstance(arch, list) and arch and all(positive_int(n) for n in arch)):
        raise ConfigError(
            f"policy metadata {where}: hyperparameters.net_arch is {arch!r:.60}; "
            "expected a list of layer sizes"
        )


def check_compatible(
    meta: Mapping[str, Any],
    *,
    feeder: str,
    hubs: Sequence[str],
    node_names: Sequence[str],
    where: str,
) -> None:
    """Raise a ConfigError unless the policy was trained for this feeder, hub set and layout
    (a shared-weights policy fits every one)."""
    if is_shared(meta):
        return
    trained_master = Path(meta["feeder_master"]).name
    if trained_master != Path(feeder).name:
        raise ConfigError(
            f"policy {where} was trained for feeder {trained_master}, not {Path(feeder).name}"
        )
    if list(meta["hubs"]) != list(hubs):
        raise ConfigError(
            f"policy {where} was trained for hubs {','.join(meta['hubs'])}, not {','.join(hubs)}"
        )
    if list(meta["node_names"]) != list(node_names):
        raise ConfigError(
            f"policy {where} expects {len(meta['node_names'])} nodes in its training order; "
            f"this feeder has {len(node_names)} in a different layout"
        )


@dataclass
class LoadedPolicy:
    """A deterministic SAC actor ready to map voltages to hub actions."""

    metadata: dict[str, Any]
    actor: NumpyActor
    path: Path

    @property
    def shared(self) -> bool:
        """One actor network for every hub's row of local features (any hub set)."""
        return is_shared(self.metadata)

    def act(
        self,
        voltages_pu: np.ndarray,
        load_multiplier: float,
        *,
        hour: int = 0,
        fleet: Any = None,
        profile: Any = None,
        hub_nodes: Any = None,
        p_max_kw: np.ndarray | None = None,
    ) -> np.ndarray:
        """Deterministic action (n_hubs, 2) for one idle-solve voltage vector (and, for the
        ``day-fleet`` observation, the hour and the fleet view; ``day-forecast``: the day's
        profile too, the forecast; ``hub-local``: the hubs' nodes and ratings)."""
        obs = self.observation(
            voltages_pu,
            load_multiplier,
            hour=hour,
            fleet=fleet,
            profile=profile,
            hub_nodes=hub_nodes,
            p_max_kw=p_max_kw,
        )
        if self.shared:  # one row per hub through the same network
            obs = obs.reshape(-1, len(self.metadata["hub_features"]))
        return np.clip(self.actor(obs), -1.0, 1.0).reshape(-1, 2)

    def observation(
        self,
        voltages_pu: np.ndarray,
        load_multiplier: float,
        *,
        hour: int = 0,
        fleet: Any = None,
        profile: Any = None,
        hub_nodes: Any = None,
        p_max_kw: np.ndarray | None = None,
    ) -> np.ndarray:
        """The actor's float32 input, built and clipped exactly as in training (a shared
        policy's: the scenario's hubs' rows, flattened; the others': the trained hubs')."""
        fn = get_observation(self.metadata["observation"])
        lo, hi = OBSERVATION_BOUNDS[self.metadata["observation"]]
        rating = float(self.metadata.get("p_max_kw", 500.0))
        if not self.shared:
            p_max_kw = np.full(len(self.metadata["hubs"]), rating)
        elif p_max_kw is None and hub_nodes is not None:
            p_max_kw = np.full(len(hub_nodes), rating)
        raw = fn(
            voltages_pu,
            load_multiplier,
            hour=hour,
            fleet=fleet,
            p_max_kw=p_max_kw,
            profile=profile,
            hub_nodes=hub_nodes,
        )
        return np.clip(raw, lo, hi).astype(np.float32)


def load_policy(path: str | Path) -> LoadedPolicy:
    """The deterministic actor of ``path`` (``.json``, ``.pt`` or ``.safetensors``) and its
    metadata, in numpy: neither torch nor stable-baselines3 is imported for a policy with its
    ``.safetensors`` weights."""
    meta = read_metadata(path)
    weights = _weights_file(user_path(path))
    shared = is_shared(meta)  # its network sees one hub's row, acts for one hub
    actor = NumpyActor(
        read_weights(weights),
        meta["hyperparameters"]["net_arch"],
        len(meta["hub_features"]) if shared else int(meta["observation_size"]),
        2 if shared else 2 * len(meta["hubs"]),
        where=weights,
    )
    return LoadedPolicy(meta, actor, weights.resolve())
