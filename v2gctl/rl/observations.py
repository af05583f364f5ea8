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
* ``day-forecast`` - ``day-fleet``, then the present λ and plugged-in share and the forecast of
  the next :data:`FORECAST_HOURS` hours' λ and participation (λ over :data:`LAM_NORM`; 0 past
  the day's end), read from the day's profile: a fleet-day policy can only keep energy for the
  peak if it knows when the peak comes (the five-hub day policy, :mod:`v2gctl.rl.demonstrations`).
* ``hub-local`` - one row of :data:`HUB_FEATURES` per hub, the same features for every hub:
  its own bus voltage, the feeder's mean and minimum node voltage (all centered as above), λ,
  the hour and its fleet's SOC and capability (as ``day-fleet``). Its size does not depend on
  the node list, and a shared-weights actor applies one network to each row, so one policy
  runs on any hub set and feeder (``--option policy=shared``, :mod:`v2gctl.rl.shared_actor`).

Every function takes ``(voltages_pu, load_multiplier)`` and, as keywords, the step's ``hour``,
its ``fleet`` view (:class:`v2gctl.controllers.base.FleetView` or ``None``), the hubs'
``p_max_kw``, the day's ``profile`` (the forecast; :class:`v2gctl.profiles.DayProfile`) and
``hub_nodes`` (per hub the positions of its bus's nodes in the voltage vector); each ignores
what it does not use.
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
#: ``day-forecast``: how many coming hours of the profile the policy sees, and the λ that
#: maps to 1 (the aggressive profile's peak).
FORECAST_HOURS = 8
LAM_NORM = 3.0


def paper_observation(voltages_pu: np.ndarray, load_multiplier: float, **_: Any) -> np.ndarray:
    """The paper's observation: every node's voltage magnitude in per unit."""
    return np.asarray(voltages_pu, dtype=np.float32)


def centered_observation(voltages_pu: np.ndarray, load_multiplier: float, **_: Any) -> np.ndarray:
    """Voltages as (v - 1) / 0.05: the band [0.95, 1.05] maps to [-1, 1]."""
    return ((np.asarray(voltages_pu, dtype=np.float64) - 1.0) / 0.05).astype(np.float32)


def fleet_features(fleet: Any, p_max_kw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per hub the fleet's mean SOC and min(P_discharge_avail / P_max, 3); without EV
    constraints a hub reads as a full fleet that never runs out (1, 3)."""
    p_max = np.asarray(p_max_kw, dtype=np.float64)
    if fleet is None:
        return np.ones_like(p_max), np.full_like(p_max, CAPABILITY_CAP)
    avail = np.asarray(fleet.p_discharge_avail_kw, dtype=np.float64)
    soc = np.asarray(fleet.mean_soc, dtype=np.float64)
    return soc, np.minimum(avail / p_max, CAPABILITY_CAP)


def day_fleet_observation(
    voltages_pu: np.ndarray,
    load_multiplier: float,
    *,
    hour: int = 0,
    fleet: Any = None,
    p_max_kw: np.ndarray | None = None,
    **_: Any,
) -> np.ndarray:
    """``centered`` + [hour / 23] + per hub [mean SOC, min(P_discharge_avail / P_max, 3)]."""
    if p_max_kw is None:
        raise ConfigError("the day-fleet observation needs the hubs' p_max_kw")
    soc, capability = fleet_features(fleet, p_max_kw)
    parts = [centered_observation(voltages_pu, load_multiplier), [hour / 23.0], soc, capability]
    return np.concatenate([np.ravel(np.asarray(x, dtype=np.float32)) for x in parts])


def day_forecast_observation(
    voltages_pu: np.ndarray,
    load_multiplier: float,
    *,
    hour: int = 0,
    fleet: Any = None,
    p_max_kw: np.ndarray | None = None,
    profile: Any = None,
    **_: Any,
) -> np.ndarray:
    """``day-fleet`` + [λ / 3, participation] now + the next hours' [λ / 3] and [participation]."""
    if profile is None:
        raise ConfigError("the day-forecast observation needs the day's profile (its forecast)")
    lam = np.asarray(profile.load_multiplier, dtype=np.float64)
    share = np.asarray(profile.participation, dtype=np.float64)
    ahead = np.arange(hour + 1, hour + 1 + FORECAST_HOURS)
    inside = ahead < lam.size
    lam_ahead = np.where(inside, lam[np.minimum(ahead, lam.size - 1)], 0.0) / LAM_NORM
    share_ahead = np.where(inside, share[np.minimum(ahead, lam.size - 1)], 0.0)
    now = [load_multiplier / LAM_NORM, share[min(hour, share.size - 1)]]
    base = day_fleet_observation(
        voltages_pu, load_multiplier, hour=hour, fleet=fleet, p_max_kw=p_max_kw
    )
    parts = [base, now, lam_ahead, share_ahead]
    return np.concatenate([np.ravel(np.asarray(x, dtype=np.float32)) for x in parts])


#: ``hub-local``: the columns of each hub's row.
HUB_FEATURES = (
    "own_voltage",
    "feeder_mean_voltage",
    "feeder_min_voltage",
    "load_multiplier",
    "hour",
    "fleet_soc",
    "fleet_capability",
)


def hub_local_observation(
    voltages_pu: np.ndarray,
    load_multiplier: float,
    *,
    hour: int = 0,
    fleet: Any = None,
    p_max_kw: np.ndarray | None = None,
    hub_nodes: Any = None,
    **_: Any,
) -> np.ndarray:
    """Per hub [own V, feeder mean V, feeder min V (centered), λ / 3, hour / 23, SOC,
    capability], flattened hub-major: ``(n_hubs * len(HUB_FEATURES),)``."""
    if hub_nodes is None or p_max_kw is None:
        raise ConfigError("the hub-local observation needs the hubs' nodes and p_max_kw")
    v = np.asarray(voltages_pu, dtype=np.float64)
    own = np.array([v[np.asarray(idx)].mean() for idx in hub_nodes])
    soc, capability = fleet_features(fleet, p_max_kw)
    rows = np.empty((own.size, len(HUB_FEATURES)))
    rows[:, 0] = (own - 1.0) / 0.05
    rows[:, 1] = (v.mean() - 1.0) / 0.05
    rows[:, 2] = (v.min() - 1.0) / 0.05
    rows[:, 3] = load_multiplier / LAM_NORM
    rows[:, 4] = hour / 23.0
    rows[:, 5] = soc
    rows[:, 6] = capability
    return rows.astype(np.float32).ravel()


OBSERVATIONS: dict[str, ObservationFn] = {
    "paper": paper_observation,
    "centered": centered_observation,
    "day-fleet": day_fleet_observation,
    "day-forecast": day_forecast_observation,
    "hub-local": hub_local_observation,
}

#: Bounds of the observation Box per function (voltages are never negative nor above 2 pu).
OBSERVATION_BOUNDS: dict[str, tuple[float, float]] = {
    "paper": (0.0, 2.0),
    "centered": (-20.0, 20.0),
    "day-fleet": (-20.0, 20.0),
    "day-forecast": (-20.0, 20.0),
    "hub-local": (-20.0, 20.0),
}


def get_observation(name: str) -> ObservationFn:
    """The observation function registered as ``name``."""
    if name not in OBSERVATIONS:
        raise ConfigError(
            f"unknown observation {name!r}; valid observations: {', '.join(sorted(OBSERVATIONS))}"
        )
    return OBSERVATIONS[name]
