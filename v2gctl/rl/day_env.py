"""Day episodes with the EV fleet in the loop: ``v2gctl/VoltageRegulationDay-v0``.

The paper's environment (:mod:`v2gctl.rl.env`) draws a new λ every step, so a policy never
learns that energy spent now is missing later. Here an episode is one simulated day, exactly
as :class:`~v2gctl.simulation.DaySimulator` runs it for an open-loop controller:

* ``reset`` draws a shipped day profile (mild or aggressive), scales its λ by a factor drawn
  from :data:`LAM_SCALE_RANGE`, draws a fleet seed, and runs the hours outside the V2G window
  with idle hubs;
* each step is one hour of the V2G window: the observation is built from the idle solve, the
  action goes through the fleet allocation (``supply.limit``), the feeder is solved again,
  the reward scores that hour and the fleet commits it (SOC, driving, ageing);
* the episode ends (``terminated``) after the day's last hour.

With the ``day-fleet`` observation and the ``hours`` reward, SAC learns to keep the fleet's
energy for the hours it can fix (``v2gctl train --phase1 --episode day``).
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from v2gctl.actions import checked_action
from v2gctl.engine import HubModel
from v2gctl.hubs import DEFAULT_P_MAX_KW, DEFAULT_Q_MAX_KVAR, parse_hub_buses
from v2gctl.rl.observations import OBSERVATION_BOUNDS, get_observation
from v2gctl.rl.rewards import get_reward

DAY_ENV_ID = "v2gctl/VoltageRegulationDay-v0"
#: The day profiles an episode is drawn from, and the range of the factor on their λ.
DAY_PROFILES = ("mild", "aggressive")
LAM_SCALE_RANGE = (0.85, 1.15)
#: Fleet seeds are drawn from [0, FLEET_SEEDS): every episode a different fleet.
FLEET_SEEDS = 100_000
#: ``day_variation`` (the share of days varied): the load curve is shifted by a whole number
#: of hours drawn from SHIFT_RANGE (a later or earlier peak), and the participation dips at
#: midday by a share drawn from DIP_RANGE (commuters away), so a policy learns days, not two
#: shipped shapes.
SHIFT_RANGE = (-2, 5)
DIP_RANGE = (0.0, 0.7)
#: Centre and width (hours) of the midday participation dip.
DIP_CENTRE, DIP_WIDTH = 12.5, 2.5


def vary_profile(profile: Any, scale: float, shift: int = 0, dip: float = 0.0) -> Any:
    """``profile`` with λ times ``scale``, the λ curve rolled ``shift`` hours later and the
    participation lowered by ``dip`` x a Gaussian bump at midday (the V2G window unchanged)."""
    day = profile.scaled(scale)
    if shift == 0 and dip == 0.0:
        return day
    import dataclasses

    hours = np.arange(len(day.participation))
    bump = np.exp(-(((hours - DIP_CENTRE) / DIP_WIDTH) ** 2))
    return dataclasses.replace(
        day,
        name=f"{day.name}+{shift}h-dip{dip:.2f}",
        load_multiplier=np.roll(day.load_multiplier, shift),
        participation=day.participation * (1.0 - dip * bump),
    )


class DayFleetEnv(gym.Env):
    """One simulated day per episode, the fleet in the loop; see the module docstring."""

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012 - gymnasium's convention

    def __init__(
        self,
        feeder: str = "ieee34",
        hubs: str | Sequence[str] = ("890",),
        reward: str = "hours",
        observation: str = "day-fleet",
        p_max_kw: float = DEFAULT_P_MAX_KW,
        q_max_kvar: float = DEFAULT_Q_MAX_KVAR,
        hub_vminpu: float = HubModel.vminpu,
        regulators: bool = False,
        fleet: str = "default",
        profiles: Sequence[str] = DAY_PROFILES,
        day_variation: float = 0.0,
    ) -> None:
        from v2gctl.simulation import DaySimulator, Scenario

        super().__init__()
        buses = parse_hub_buses(hubs) if isinstance(hubs, str) else tuple(hubs)
        self.reward_name, self.observation_name = reward, observation
        self.day_variation = day_variation
        self.reward_fn = get_reward(reward)
        self.observation_fn = get_observation(observation)
        self.sims = [
            DaySimulator(
                Scenario(
                    feeder=feeder,
                    profile=profile,
                    hubs=buses,
                    p_max_kw=p_max_kw,
                    q_max_kvar=q_max_kvar,
                    hub_vminpu=hub_vminpu,
                    regulators=regulators,
                    fleet=fleet,
                )
            )
            for profile in profiles
        ]
        self.sim = self.sims[0]
        self.hubs = self.sim.hubs
        self.feeder_path = self.sim.feeder_path
        self.p_max, self.q_max = self.sim.p_max, self.sim.q_max
        self._zeros = np.zeros(len(self.hubs))
        self._lam = np.asarray(self.sim.profile.load_multiplier, dtype=float)
        self.day_profile = self.sim.profile
        self.fleet_seed = 0
        self.hour = 0
        self._v_idle = np.ones(len(self.node_names))
        size = self._observe().size
        lo, hi = OBSERVATION_BOUNDS[observation]
        self.observation_space = gym.spaces.Box(lo, hi, shape=(size,), dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(2 * len(self.hubs),), dtype=np.float32)
        self._violations = self._steps = 0

    @property
    def node_names(self) -> tuple[str, ...]:
        return self.sim.engine.node_names

    def _observe(self) -> np.ndarray:
        obs = self.observation_fn(
            self._v_idle,
            float(self._lam[min(self.hour, len(self._lam) - 1)]),
            hour=self.hour,
            fleet=self.sim.supply.view(),
            p_max_kw=self.p_max,
            profile=self.day_profile,
            hub_nodes=self.sim.hub_nodes,
        )
        lo, hi = OBSERVATION_BOUNDS[self.observation_name]
        return np.clip(obs, lo, hi).astype(np.float32)

    def _to_next_active_hour(self) -> bool:
        """Run idle hours up to the next V2G hour (its idle solve kept); True at the day's end."""
        sim, zeros = self.sim, self._zeros
        while self.hour < len(self._lam):
            sim.engine.set_load_multiplier(float(self._lam[self.hour]))
            share = float(self.day_profile.participation[self.hour])
            sim.supply.start_hour(self.hour, share, 1.0)
            sim.engine.set_hub_setpoints(zeros, zeros)
            v = sim.engine.solve()
            if sim.profile.v2g_active[self.hour]:
                self._v_idle = v
                return False
            sim.supply.commit(sim.supply.limit(zeros, zeros), 1.0)
            self.hour += 1
        return True

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """A new day; ``options`` may fix ``profile`` (index), ``scale`` and ``fleet_seed``
        (and, with ``day_variation``, ``shift`` and ``dip``)."""
        super().reset(seed=seed)
        options = options or {}
        rng = self.np_random
        pick = int(rng.integers(len(self.sims)))
        scale = float(rng.uniform(*LAM_SCALE_RANGE))
        fleet_seed = int(rng.integers(FLEET_SEEDS))
        self.sim = self.sims[int(options.get("profile", pick))]
        self.scale = float(options.get("scale", scale))
        shift, dip = 0, 0.0
        if self.day_variation:  # drawn only here: the plain env's draws stay as they were
            shift = int(rng.integers(SHIFT_RANGE[0], SHIFT_RANGE[1] + 1))
            dip = float(rng.uniform(*DIP_RANGE))
            if rng.uniform() >= self.day_variation:
                shift, dip = 0, 0.0
        shift, dip = int(options.get("shift", shift)), float(options.get("dip", dip))
        #: Today's profile (λ scaled, maybe varied): the forecast a ``day-forecast`` policy sees.
        self.day_profile = vary_profile(self.sim.profile, self.scale, shift, dip)
        self._lam = np.asarray(self.day_profile.load_multiplier, dtype=float)
        self.fleet_seed = int(options.get("fleet_seed", fleet_seed))
        self.sim.supply.reset(self.fleet_seed)
        # The matrix kept, as when the shipped fleet-day policies were trained (README:
        # retraining gives their weights bit for bit); the full flat start would make an episode
        # independent of the earlier ones in the last bits (~1e-7 pu) too.
        self.sim.engine.flat_start(keep_system_matrix=True)
        self.hour = self._violations = self._steps = 0
        self.hourly_means: list[float] = []
        self._to_next_active_hour()
        return self._observe(), {"load_multiplier": float(self._lam[self.hour])}

    def controller_context(self) -> Any:
        """Today's scenario as a controller sees it (scaled profile, fleet seed): an expert
        such as the oracle plans the episode's own day (:mod:`v2gctl.rl.demonstrations`)."""
        import dataclasses

        ctx = self.sim.context()
        return dataclasses.replace(ctx, profile=self.day_profile, seed=self.fleet_seed)

    def controller_observation(self) -> Any:
        """The present hour's :class:`~v2gctl.controllers.base.Observation` (idle solve), as
        :class:`~v2gctl.simulation.DaySimulator` hands it to an open-loop controller."""
        from v2gctl.controllers.base import Observation

        return Observation(
            hour=self.hour,
            load_multiplier=float(self._lam[self.hour]),
            node_voltages_pu=self._v_idle,
            hub_voltages_pu=self.sim.hub_voltages(self._v_idle),
            fleet=self.sim.supply.view(),
        )

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        sim = self.sim
        a = checked_action(action, len(self.p_max), flat=True)  # exactly the action space's
        dispatch = sim.supply.limit(a[:, 0] * self.p_max, a[:, 1] * self.q_max)
        sim.engine.set_hub_setpoints(dispatch.p_kw, dispatch.q_kvar)
        v = sim.engine.solve()
        delivered = np.column_stack([dispatch.p_kw / self.p_max, dispatch.q_kvar / self.q_max])
        reward = float(self.reward_fn(v, delivered))
        mean = float(v.mean())
        self.hourly_means.append(mean)
        violated = mean < 0.95 or mean > 1.05
        self._steps += 1
        self._violations += violated
        info = {
            "hour": self.hour,
            "feeder_mean_pu": mean,
            "violation": violated,
            "violation_rate": self._violations / self._steps,
            "p_set_kw": dispatch.p_kw.copy(),
            "q_set_kvar": dispatch.q_kvar.copy(),
        }
        sim.supply.commit(dispatch, 1.0)
        self.hour += 1
        done = self._to_next_active_hour()
        obs = np.zeros(self.observation_space.shape, np.float32) if done else self._observe()
        return obs, reward, done, False, info


def register() -> None:
    """Register :data:`DAY_ENV_ID` with gymnasium (idempotent)."""
    if DAY_ENV_ID not in gym.registry:
        gym.register(id=DAY_ENV_ID, entry_point="v2gctl.rl.day_env:DayFleetEnv")


# Importing either env registers both, as importing the package did (v2gctl.rl's docstring).
importlib.import_module("v2gctl.rl").register()
