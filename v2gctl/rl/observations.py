"""Observation functions: what the agent sees, handed to the environment by name.

An observation function maps the idle solve of a step (every node's per-unit voltage with the
hubs idle, in the engine's node order) and the step's load multiplier to a flat float32
vector. The same function builds the observation in training (:mod:`v2gctl.rl.env`) and in
deployment (:mod:`v2gctl.controllers.sac`), so the two cannot drift apart.

* ``paper`` - the paper's MDP: the node voltages in per unit, as they are.
* ``centered`` - the same voltages as deviations from 1 pu in units of 0.05 pu (the band's
  half width), so the network's inputs are of order one instead of all sitting near 1.0.
* ``day-fleet`` - ``centered``, then the hour of the day (h / 23) and per hub the fleet's mean
  SOC and its discharge capability over the hub rating (at most 3): what a policy needs to
  spend a day's energy where it fixes an hour (:mod:`v2gctl.rl.day_env`). Without EV
  constraints a hub reads as a full, unlimited fleet (SOC 1, capability 3).

Every function takes ``(voltages_pu, load_multiplier)`` and, as keywords, the step's ``hour``,
its ``fleet`` view (:class:`v2gctl.controllers.base.FleetView` or ``None``) and the hubs'
``p_max_kw``; the first two ignore them.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from v2gctl.errors import ConfigError

#: (node voltages pu, load multiplier, **step context) -> observation vector.
ObservationFn = Callable[..., np.ndarray]

#: ``day-fleet``: the capability feature's ceiling (in hub ratings).
CAPABILITY_CAP = 3.0


def paper_observation(voltages_pu: np.ndarray, load_multiplier: float, **_: Any) -> np.ndarray:
    """The paper's observation: every node's voltage magnitude in per unit."""
    return np.asarray(voltages_pu, dtype=np.float32)


def centered_observation(voltages_pu: np.ndarray, load_multiplier: float, **_: Any) -> np.ndarray:
    """Voltages as (v - 1) / 0.05: the band [0.95, 1.05] maps to [-1, 1]."""
    return ((np.asarray(voltages_pu, dtype=np.float64) - 1.0) / 0.05).astype(np.float32)


def day_fleet_observation(
    voltages_pu: np.ndarray,
    load_multiplier: float,
    *,
    hour: int = 0,
    fleet: Any = None,
    p_max_kw: np.ndarray | None = None,
) -> np.ndarray:
    """``centered`` + [hour / 23] + per hub [mean SOC, min(P_discharge_avail / P_max, 3)]."""
    if p_max_kw is None:
        raise ConfigError("the day-fleet observation needs the hubs' p_max_kw")
    p_max = np.asarray(p_max_kw, dtype=np.float64)
    if fleet is None:  # hubs limited by their rating only: a full fleet that never runs out
        soc, capability = np.ones_like(p_max), np.full_like(p_max, CAPABILITY_CAP)
    else:
        soc = np.asarray(fleet.mean_soc, dtype=np.float64)
        avail = np.asarray(fleet.p_discharge_avail_kw, dtype=np.float64)
        capability = np.minimum(avail / p_max, CAPABILITY_CAP)
    parts = [centered_observation(voltages_pu, load_multiplier), [hour / 23.0], soc, capability]
    return np.concatenate([np.ravel(np.asarray(x, dtype=np.float32)) for x in parts])


OBSERVATIONS: dict[str, ObservationFn] = {
    "paper": paper_observation,
    "centered": centered_observation,
    "day-fleet": day_fleet_observation,
}

#: Bounds of the observation Box per function (voltages are never negative nor above 2 pu).
OBSERVATION_BOUNDS: dict[str, tuple[float, float]] = {
    "paper": (0.0, 2.0),
    "centered": (-20.0, 20.0),
    "day-fleet": (-20.0, 20.0),
}


def get_observation(name: str) -> ObservationFn:
    """The observation function registered as ``name``."""
    if name not in OBSERVATIONS:
        raise ConfigError(
            f"unknown observation {name!r}; valid observations: {', '.join(sorted(OBSERVATIONS))}"
        )
    return OBSERVATIONS[name]
