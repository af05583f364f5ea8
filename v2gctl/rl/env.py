"""The Gymnasium environment of the paper's MDP: ``v2gctl/VoltageRegulation-v0``.

Each step is one control step on the feeder, as in a simulated hour of
:class:`~v2gctl.simulation.DaySimulator`:

1. the step's load multiplier λ was drawn uniformly from ``load_multiplier_range`` (anew each
   step: the observations of successive steps are independent, as hours of different days);
2. the observation is built from the idle solve at that λ (hubs at zero), exactly the
   voltages a controller is shown in the day simulation;
3. the action ``[a_P, a_Q]`` per hub in [-1, 1] requests ``P = a_P·P_max``, ``Q = a_Q·Q_max``;
   the supply (ratings only, or an EV fleet) makes it feasible; the feeder is solved again and
   the reward function scores the resulting node voltages. An action that is not exactly
   the action space's hub-major ``(2*n_hubs,)``, or holds NaN/inf, raises
   :class:`~v2gctl.actions.ActionError` (a ``ValueError``), never reshaped.

Episodes are ``episode_length`` steps long and end by truncation (there is no terminal state).
Each environment owns its own :class:`~v2gctl.engine.FeederEngine` (one OpenDSS context).
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from v2gctl.actions import checked_action
from v2gctl.engine import FeederEngine, HubModel
from v2gctl.errors import ConfigError, SolveError
from v2gctl.hubs import DEFAULT_P_MAX_KW, DEFAULT_Q_MAX_KVAR, connect_hubs
from v2gctl.metrics import V_MAX, V_MIN
from v2gctl.resources import resolve_feeder
from v2gctl.rl.observations import OBSERVATION_BOUNDS, get_observation
from v2gctl.rl.rewards import get_reward
from v2gctl.supply import HubSupply, make_supply

ENV_ID = "v2gctl/VoltageRegulation-v0"
#: The paper's phase-1 range of the load multiplier.
PAPER_LOAD_RANGE = (0.1, 4.0)
PAPER_EPISODE_LENGTH = 100
#: Share of EVs plugged in, drawn per step when a fleet is on (the shipped profiles' range).
PARTICIPATION_RANGE = (0.45, 0.85)


class VoltageRegulationEnv(gym.Env):
    """V2G hubs regulating the feeder's voltages; see the module docstring.

    Args:
        feeder: shipped feeder name or OpenDSS master path.
        hubs: hub buses (``"890,844"`` or a sequence).
        load_multiplier_range: (low, high) of the uniform λ draw.
        episode_length: steps per episode.
        reward: name in :data:`v2gctl.rl.rewards.REWARDS`.
        observation: name in :data:`v2gctl.rl.observations.OBSERVATIONS`.
        p_max_kw, q_max_kvar: hub ratings.
        hub_vminpu: OpenDSS generator vminpu of the hubs.
        regulators: keep the feeder's RegControls active.
        fleet: ``None`` for hubs limited by rating only (phase 1), or a fleet name/path whose
            EVs limit the hubs (participation drawn per step from 45-85 %).
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012 - gymnasium's convention

    def __init__(
        self,
        feeder: str = "ieee34",
        hubs: str | Sequence[str] = ("890",),
        load_multiplier_range: tuple[float, float] = PAPER_LOAD_RANGE,
        episode_length: int = PAPER_EPISODE_LENGTH,
        reward: str = "paper",
        observation: str = "paper",
        p_max_kw: float = DEFAULT_P_MAX_KW,
        q_max_kvar: float = DEFAULT_Q_MAX_KVAR,
        hub_vminpu: float = HubModel.vminpu,
        regulators: bool = False,
        fleet: str | None = None,
    ) -> None:
        super().__init__()
        low, high = (float(x) for x in load_multiplier_range)
        if not 0.0 < low <= high <= 10.0:
            raise ConfigError(
                f"load multiplier range ({low}, {high}) must satisfy 0 < low <= high <= 10"
            )
        if int(episode_length) < 1:
            raise ConfigError(f"episode length {episode_length} must be at least 1")
        self.lam_range = (low, high)
        self.episode_length = int(episode_length)
        self.reward_name, self.observation_name = reward, observation
        self.reward_fn = get_reward(reward)
        self.observation_fn = get_observation(observation)
        self.feeder_path = resolve_feeder(feeder)
        self.engine = FeederEngine(self.feeder_path, regulators=regulators)
        self.hubs = connect_hubs(
            self.engine, hubs, p_max_kw=p_max_kw, q_max_kvar=q_max_kvar, vminpu=hub_vminpu
        )
        self.p_max = np.array([h.p_max_kw for h in self.hubs])
        self.q_max = np.array([h.q_max_kvar for h in self.hubs])
        self.fleet = fleet
        self.supply: HubSupply = make_supply(self.hubs, fleet)
        n_hubs = len(self.hubs)
        self._zeros = np.zeros(n_hubs)
        self.hub_nodes = tuple(self.engine.node_indices(h.bus) for h in self.hubs)
        ones = np.ones(len(self.engine.node_names))
        size = self.observation_fn(ones, 1.0, p_max_kw=self.p_max, hub_nodes=self.hub_nodes).size
        lo, hi = OBSERVATION_BOUNDS[observation]
        self.observation_space = gym.spaces.Box(lo, hi, shape=(size,), dtype=np.float32)
        #: Per hub (a_P, a_Q), flattened hub-major: [a_P0, a_Q0, a_P1, a_Q1, ...].
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(2 * n_hubs,), dtype=np.float32)
        self._lam = 1.0
        self._t = 0
        self._violations = 0

    @property
    def node_names(self) -> tuple[str, ...]:
        return self.engine.node_names

    @property
    def hub_buses(self) -> tuple[str, ...]:
        return tuple(h.bus for h in self.hubs)

    # -- the MDP ------------------------------------------------------------------------------
    def _observe(self, voltages_pu: np.ndarray, load_multiplier: float) -> np.ndarray:
        """The observation function on one idle solve, with the step's context."""
        return self.observation_fn(
            voltages_pu,
            load_multiplier,
            hour=self._t % 24,
            fleet=self.supply.view(),
            p_max_kw=self.p_max,
            hub_nodes=self.hub_nodes,
        )

    def _idle_observation(self) -> np.ndarray:
        """Draw the next λ, solve with the hubs idle and build the observation."""
        self._lam = float(self.np_random.uniform(*self.lam_range))
        if self.fleet is not None:
            share = float(self.np_random.uniform(*PARTICIPATION_RANGE))
            self.supply.start_hour(self._t % 24, share, 1.0)
        self.engine.set_load_multiplier(self._lam)
        self.engine.set_hub_setpoints(self._zeros, self._zeros)
        self._v_idle = self.engine.solve()
        obs = self._observe(self._v_idle, self._lam)
        # np.clip's result, several times cheaper on a vector this short
        return np.minimum(np.maximum(obs, self.observation_space.low), self.observation_space.high)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self._t = 0
        self._violations = 0
        # Bit-identical to a recompile (tested) at a fraction of its cost, and no new context.
        self.engine.flat_start()
        self.supply.reset(int(self.np_random.integers(2**31 - 1)))
        return self._idle_observation(), {"load_multiplier": self._lam}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = checked_action(action, len(self.p_max), flat=True)  # exactly the action space's
        dispatch = self.supply.limit(a[:, 0] * self.p_max, a[:, 1] * self.q_max)
        solve_failed = False
        try:
            self.engine.set_hub_setpoints(dispatch.p_kw, dispatch.q_kvar)
            v = self.engine.solve()
        except SolveError:
            # The engine is left usable with idle hubs; score the step as if nothing was done.
            solve_failed, v = True, self._v_idle
        self.supply.commit(dispatch, 1.0)
        delivered = np.empty((len(self.p_max), 2))
        np.divide(dispatch.p_kw, self.p_max, out=delivered[:, 0])
        np.divide(dispatch.q_kvar, self.q_max, out=delivered[:, 1])
        reward = float(self.reward_fn(v, delivered))
        violated = bool(v.min() < V_MIN or v.max() > V_MAX)  # a node outside the band
        self._t += 1
        self._violations += violated
        info = {
            "load_multiplier": self._lam,
            "violation": violated,
            "feeder_mean_pu": float(v.mean()),
            "node_min_pu": float(v.min()),
            "solve_failed": solve_failed,
            "p_set_kw": dispatch.p_kw.copy(),
            "q_set_kvar": dispatch.q_kvar.copy(),
            "violation_rate": self._violations / self._t,
        }
        truncated = self._t >= self.episode_length
        return self._idle_observation(), reward, False, truncated, info


def make_env(**kwargs: Any) -> VoltageRegulationEnv:
    """Build the environment directly (what ``gymnasium.make(ENV_ID, ...)`` does, unwrapped)."""
    return VoltageRegulationEnv(**kwargs)


def register() -> None:
    """Register :data:`ENV_ID` with gymnasium (idempotent)."""
    if ENV_ID not in gym.registry:
        gym.register(
            id=ENV_ID,
            entry_point="v2gctl.rl.env:VoltageRegulationEnv",
            max_episode_steps=None,
        )


# Importing either env registers both, as importing the package did (v2gctl.rl's docstring).
importlib.import_module("v2gctl.rl").register()
