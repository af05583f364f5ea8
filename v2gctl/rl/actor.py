"""The deterministic SAC actor in numpy: deployment without torch or stable-baselines3.

Phase 2 only needs the actor's mean action, ``tanh(mu(MLP(obs)))``: three small matrix
products. Building SB3's whole ``SACPolicy`` for it (critics, three Adam optimisers, whose
constructor imports ``torch._dynamo``) cost seconds and ~300 MB per process. The weights are
read from a ``.safetensors`` file (no pickle, no torch needed), or from a torch ``.pt``
``state_dict`` of a run trained before the ``.safetensors`` copy existed. Training and
``--resume`` keep SB3.

Layer names are SB3's ``Actor``: ``latent_pi.{0,2,...}`` (Linear, each followed by ReLU), ``mu``
(the mean), ``log_std`` (unused: the deterministic action ignores the spread).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from v2gctl.errors import ConfigError

COMPUTE = np.float64


class NumpyActor:
    """``tanh(mu(relu(... relu(W0 x + b0) ...)))`` in float32, as torch computes it.

    Args:
        weights: SB3 actor ``state_dict`` entries as arrays (``latent_pi.0.weight``, ...).
        net_arch: hidden layer sizes (the policy metadata's ``hyperparameters.net_arch``).
        observation_size, action_size: the input and output widths the weights must have.
        where: the file named in errors.
    """

    def __init__(
        self,
        weights: Mapping[str, np.ndarray],
        net_arch: Sequence[int],
        observation_size: int,
        action_size: int,
        where: str | Path,
    ) -> None:
        names = [f"latent_pi.{2 * i}" for i in range(len(net_arch))] + ["mu"]
        widths = [observation_size, *net_arch, action_size]
        self.layers: list[tuple[np.ndarray, np.ndarray]] = []
        for name, n_in, n_out in zip(names, widths, widths[1:], strict=False):
            w, b = weights.get(f"{name}.weight"), weights.get(f"{name}.bias")
            if w is None or b is None or w.shape != (n_out, n_in) or b.shape != (n_out,):
                found = "missing" if w is None or b is None else f"{w.shape} + {b.shape}"
                raise ConfigError(
                    f"policy weights {where} do not match their metadata: layer {name} is "
                    f"{found}; expected ({n_out}, {n_in}) + ({n_out},)"
                )
            # Transposed once here, so each call is x @ W (contiguous, no copy per call).
            self.layers.append((np.ascontiguousarray(w.T, dtype=COMPUTE), np.asarray(b, COMPUTE)))

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        """The deterministic action in [-1, 1] for one float32 observation vector."""
        x = np.asarray(observation, dtype=COMPUTE)
        *hidden, (w_mu, b_mu) = self.layers
        for w, b in hidden:
            x = np.maximum(x @ w + b, 0.0)
        return np.tanh(x @ w_mu + b_mu)


def read_weights(path: Path) -> dict[str, np.ndarray]:
    """An actor's weights from ``path`` (``.safetensors``; a ``.pt`` needs torch)."""
    if not path.is_file():
        raise ConfigError(f"policy weights {path} do not exist")
    try:
        if path.suffix == ".safetensors":
            from safetensors.numpy import load_file

            return load_file(path)
        import torch

        state = torch.load(path, map_location="cpu", weights_only=True)
        return {k: v.detach().numpy() for k, v in state.items()}
    except Exception as exc:  # safetensors, torch and pickle raise their own types
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ConfigError(f"policy weights {path} cannot be read: {first}") from None


def write_weights(path: Path, weights: Mapping[str, np.ndarray]) -> None:
    """Write actor weights as ``.safetensors`` (atomically)."""
    from safetensors.numpy import save

    from v2gctl.outputs import atomic_write_bytes

    arrays = {k: np.ascontiguousarray(v, dtype=np.float32) for k, v in weights.items()}
    atomic_write_bytes(path, save(arrays))
