"""SAC with one actor network shared by every hub (``v2gctl train --policy shared``).

The paper's actor maps the whole feeder's node voltages to every hub's action, so it is tied
to one feeder's node list and one hub count. Here the observation is one row of local features
per hub (:func:`v2gctl.rl.observations.hub_local_observation`) and the actor applies the *same*
MLP to each row, giving that hub's ``(a_P, a_Q)``: the weights do not depend on how many hubs
there are or where, so one trained actor runs on any hub set and feeder.

Training is SB3's SAC unchanged: the squashed Gaussian is over all hubs' actions at once, so
the entropy term and the log-probabilities are SAC's. The critics are SB3's ordinary ones,
over the training hub set's whole observation and action (centralised training, decentralised
acting: only the actor is deployed, :mod:`v2gctl.rl.actor` runs it in numpy row by row).
The actor's layers keep SB3's names and shapes for one hub (``latent_pi.*``, ``mu``,
``log_std``), so the shipped ``.pt``/``.safetensors`` files have the usual layout.
"""

from __future__ import annotations

from typing import Any

import torch as th
from stable_baselines3.common.torch_layers import create_mlp
from stable_baselines3.sac.policies import LOG_STD_MAX, LOG_STD_MIN, Actor, SACPolicy

from v2gctl.rl.observations import HUB_FEATURES


class SharedActor(Actor):
    """SB3's SAC actor with one MLP applied to each hub's row of ``hub_features`` inputs."""

    def __init__(self, *args: Any, hub_features: int, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.hub_features = hub_features
        arch = list(self.net_arch)
        self.latent_pi = th.nn.Sequential(*create_mlp(hub_features, -1, arch, self.activation_fn))
        last = arch[-1] if arch else hub_features
        self.mu = th.nn.Linear(last, 2)
        self.log_std = th.nn.Linear(last, 2)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return {**super()._get_constructor_parameters(), "hub_features": self.hub_features}

    def get_action_dist_params(
        self, obs: th.Tensor
    ) -> tuple[th.Tensor, th.Tensor, dict[str, th.Tensor]]:
        """Mean and log-std of every hub's ``(a_P, a_Q)``, hub-major ``(batch, 2 * n_hubs)``;
        the hub count is the observation's width over ``hub_features``."""
        features = self.extract_features(obs, self.features_extractor)
        batch = features.shape[0]
        latent = self.latent_pi(features.reshape(-1, self.hub_features))
        mean = self.mu(latent).reshape(batch, -1)
        log_std = th.clamp(self.log_std(latent).reshape(batch, -1), LOG_STD_MIN, LOG_STD_MAX)
        return mean, log_std, {}


class SharedSACPolicy(SACPolicy):
    """SB3's SACPolicy whose actor is a :class:`SharedActor`."""

    def __init__(self, *args: Any, hub_features: int = len(HUB_FEATURES), **kwargs: Any) -> None:
        # Read by make_actor, which SACPolicy.__init__ calls (through _build).
        self.hub_features = hub_features
        super().__init__(*args, **kwargs)

    def make_actor(self, features_extractor: Any = None) -> SharedActor:
        kwargs = self._update_features_extractor(self.actor_kwargs, features_extractor)
        return SharedActor(**kwargs, hub_features=self.hub_features).to(self.device)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return {**super()._get_constructor_parameters(), "hub_features": self.hub_features}


def policy_kwargs(actor_arch: tuple[int, ...], critic_arch: tuple[int, ...]) -> dict[str, Any]:
    """SB3 ``policy_kwargs`` of a shared policy (``actor_arch``: the per-hub network's)."""
    return {
        "net_arch": {"pi": list(actor_arch), "qf": list(critic_arch)},
        "hub_features": len(HUB_FEATURES),
    }
