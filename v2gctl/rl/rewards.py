"""Reward functions, handed to the environment by name (as EV2Gym does).

A reward function maps the node voltages after the action (per unit) and the delivered
action (per hub ``P/P_max, Q/Q_max``) to a float. The metric that the paper reports is computed
from the *hourly feeder mean* of the node voltages, while its reward counts each node's
violation; ``mean_aware`` adds the mean's violation to the paper's reward, so the agent is told
about the figure it is judged by. ``energy_aware`` also charges for battery power (|P|; reactive
power costs the batteries nothing), so the agent prefers vars and spends an EV fleet's energy
where it buys the most voltage. ``hours`` scores what the tables count, one hour at a time:
+10 when the feeder mean is in the band, minus 100 x the mean's violation, minus 10 x the
hubs' apparent power used (sum of hypot(P/P_max, Q/Q_max): with EVs vars cost battery power
too), so an hour already in the band is worth no energy and a fleet keeps it for the hours it
can fix (the day episodes of :mod:`v2gctl.rl.day_env`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from v2gctl.errors import ConfigError
from v2gctl.metrics import V_MAX, V_MIN

#: (node voltages after the action in pu, delivered action (n_hubs, 2) or None) -> reward.
RewardFn = Callable[[np.ndarray, np.ndarray | None], float]

#: The paper's bonus for a step with every node inside [0.95, 1.05] pu.
IN_BAND_BONUS = 10.0
#: The paper's penalty per pu of violation, summed over nodes.
VIOLATION_WEIGHT = 100.0
#: ``energy_aware``: cost of one hub at full active power for a step (one in-band step earns 10).
ENERGY_WEIGHT = 5.0


def violation_sizes(voltages_pu: np.ndarray) -> np.ndarray:
    """Per node: how far (pu) its voltage lies outside [0.95, 1.05]; 0 inside."""
    v = np.asarray(voltages_pu, dtype=np.float64)
    return np.maximum(V_MIN - v, 0.0) + np.maximum(v - V_MAX, 0.0)


def paper_reward(voltages_pu: np.ndarray, action: np.ndarray | None = None) -> float:
    """+10 when every node is inside the band, else minus 100 x the sum of the violations."""
    excess = violation_sizes(voltages_pu)
    if not excess.any():
        return IN_BAND_BONUS
    return -VIOLATION_WEIGHT * float(excess.sum())


def mean_aware_reward(voltages_pu: np.ndarray, action: np.ndarray | None = None) -> float:
    """The paper's reward minus 100 x (number of nodes) x the feeder mean's violation.

    The mean term is scaled by the node count so that it weighs like a violation of every node;
    it is zero whenever the hourly mean is inside the band, so the paper's reward is unchanged
    there.
    """
    v = np.asarray(voltages_pu, dtype=np.float64)
    mean_excess = float(violation_sizes(np.array([v.mean()]))[0])
    return paper_reward(v) - VIOLATION_WEIGHT * v.size * mean_excess


def energy_aware_reward(voltages_pu: np.ndarray, action: np.ndarray | None = None) -> float:
    """``mean_aware`` minus 5 x the sum over hubs of |P| / P_max (battery power used)."""
    used = 0.0 if action is None else float(np.abs(np.asarray(action)[:, 0]).sum())
    return mean_aware_reward(voltages_pu) - ENERGY_WEIGHT * used


#: ``hours``: reward of an hour whose feeder mean is in the band, and the cost of power.
HOUR_BONUS = 10.0
HOURS_ENERGY_WEIGHT = 10.0


def hours_reward(voltages_pu: np.ndarray, action: np.ndarray | None = None) -> float:
    """+10 if the feeder mean is in the band, -100 x its violation, -10 x power used."""
    mean = float(np.mean(np.asarray(voltages_pu, dtype=np.float64)))
    excess = float(violation_sizes(np.array([mean]))[0])
    used = 0.0 if action is None else float(np.hypot(*np.asarray(action).T).sum())
    bonus = HOUR_BONUS if excess == 0 else 0.0
    return bonus - VIOLATION_WEIGHT * excess - HOURS_ENERGY_WEIGHT * used


REWARDS: dict[str, RewardFn] = {
    "paper": paper_reward,
    "mean_aware": mean_aware_reward,
    "energy_aware": energy_aware_reward,
    "hours": hours_reward,
}


def get_reward(name: str) -> RewardFn:
    """The reward function registered as ``name``."""
    if name not in REWARDS:
        raise ConfigError(f"unknown reward {name!r}; valid rewards: {', '.join(sorted(REWARDS))}")
    return REWARDS[name]
