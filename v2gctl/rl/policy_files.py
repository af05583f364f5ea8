"""A shipped or trained policy on disk: the actor's weights plus a metadata JSON.

``NAME.pt`` holds only the SAC actor's ``state_dict`` (a few hundred kB; no critics, optimiser
or replay buffer); ``NAME.json`` says what the policy was trained for (feeder, hubs and ratings,
the observation function and its node layout, the reward), how (steps, seed, hyperparameters,
torch threads, library versions) and the command that reproduces it. Loading a policy for a
different feeder, hub set or node layout fails with a :class:`~v2gctl.errors.ConfigError`.
"""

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
from v2gctl.rl.observations import OBSERVATION_BOUNDS, get_observation

FORMAT = "v2gctl-sac-policy/1"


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
    """Write ``path.pt`` (actor weights) and ``path.json`` (metadata) for a trained SAC model."""
    import io

    import torch

    from v2gctl.outputs import atomic_write_bytes

    weights, meta_path = path.with_suffix(".pt"), path.with_suffix(".json")
    buffer = io.BytesIO()
    torch.save(model.policy.actor.state_dict(), buffer)
    atomic_write_bytes(weights, buffer.getvalue())
    write_json(meta_path, {"format": FORMAT, "weights": weights.name, **metadata})
    return weights, meta_path


def copy_policy(source: str | Path, dest: str | Path) -> Path:
    """Copy a policy (``.pt`` + ``.json``) to ``dest`` (a stem), e.g. into ``policies/``."""
    meta = read_metadata(source)
    dest = Path(dest).expanduser()
    src_weights = Path(source).expanduser().with_suffix(".pt")
    from v2gctl.outputs import atomic_write_bytes

    atomic_write_bytes(dest.with_suffix(".pt"), src_weights.read_bytes())
    write_json(dest.with_suffix(".json"), {**meta, "weights": dest.with_suffix(".pt").name})
    return dest.with_suffix(".json")


def read_metadata(path: str | Path) -> dict[str, Any]:
    """The metadata of a policy given as its ``.json`` or ``.pt`` path."""
    meta_path = Path(path).expanduser().with_suffix(".json")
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
    """Raise a ConfigError unless the policy was trained for this feeder, hub set and layout."""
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
    actor: Any
    path: Path

    def act(
        self,
        voltages_pu: np.ndarray,
        load_multiplier: float,
        *,
        hour: int = 0,
        fleet: Any = None,
        profile: Any = None,
    ) -> np.ndarray:
        """Deterministic action (n_hubs, 2) for one idle-solve voltage vector (and, for the
        ``day-fleet`` observation, the hour and the fleet view; ``day-forecast``: the day's
        profile too, the forecast)."""
        import torch

        fn = get_observation(self.metadata["observation"])
        lo, hi = OBSERVATION_BOUNDS[self.metadata["observation"]]
        p_max = np.full(len(self.metadata["hubs"]), float(self.metadata.get("p_max_kw", 500.0)))
        raw = fn(
            voltages_pu, load_multiplier, hour=hour, fleet=fleet, p_max_kw=p_max, profile=profile
        )
        obs = np.clip(raw, lo, hi).astype(np.float32)
        with torch.no_grad():
            a = self.actor(torch.as_tensor(obs[None, :]), deterministic=True)
        return np.clip(a.numpy()[0].astype(np.float64), -1.0, 1.0).reshape(-1, 2)


def load_policy(path: str | Path) -> LoadedPolicy:
    """Rebuild the SAC actor from ``path`` (``.pt`` or ``.json``) and its metadata."""
    import gymnasium as gym
    import torch
    from stable_baselines3.sac.policies import SACPolicy

    meta = read_metadata(path)
    weights = Path(path).expanduser().with_suffix(".pt")
    if not weights.is_file():
        raise ConfigError(f"policy weights {weights} do not exist")
    lo, hi = OBSERVATION_BOUNDS[meta["observation"]]
    obs_space = gym.spaces.Box(lo, hi, shape=(int(meta["observation_size"]),), dtype=np.float32)
    act_space = gym.spaces.Box(-1.0, 1.0, shape=(2 * len(meta["hubs"]),), dtype=np.float32)
    policy = SACPolicy(
        obs_space,
        act_space,
        lr_schedule=lambda _: 0.0,
        net_arch=list(meta["hyperparameters"]["net_arch"]),
    )
    try:
        state = torch.load(weights, map_location="cpu", weights_only=True)
        policy.actor.load_state_dict(state)
    except (RuntimeError, OSError, KeyError) as exc:
        raise ConfigError(f"policy weights {weights} do not match their metadata: {exc}") from None
    policy.actor.eval()
    return LoadedPolicy(meta, policy.actor, weights.resolve())
