"""Observation functions: what the agent sees, handed to the environment by name.

An observation function maps the idle solve of a step (every node's per-unit voltage with the
hubs idle, in the engine's node order) and the step's load multiplier to a flat float32
vector. The same function builds the observation in training (:mod:`v2gctl.rl.env`) and in
deployment (:mod:`v2gctl.controllers.sac`), so the two cannot drift apart.

* ``paper`` - the paper's MDP: the node voltages in per unit, as they are.
* ``centered`` - the same voltages as deviations from 1 pu in units of 0.05 pu (the band's
  half width), so the network's inputs are of order one instead of all sitting near 1.0.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from v2gctl.errors import ConfigError

#: (node voltages pu, load multiplier) -> observation vector.
ObservationFn = Callable[[np.ndarray, float], np.ndarray]


def paper_observation(voltages_pu: np.ndarray, load_multiplier: float) -> np.ndarray:
    """The paper's observation: every node's voltage magnitude in per unit."""
    return np.asarray(voltages_pu, dtype=np.float32)


def centered_observation(voltages_pu: np.ndarray, load_multiplier: float) -> np.ndarray:
    """Voltages as (v - 1) / 0.05: the band [0.95, 1.05] maps to [-1, 1]."""
    return ((np.asarray(voltages_pu, dtype=np.float64) - 1.0) / 0.05).astype(np.float32)


OBSERVATIONS: dict[str, ObservationFn] = {
    "paper": paper_observation,
    "centered": centered_observation,
}

#: Bounds of the observation Box per function (voltages are never negative nor above 2 pu).
OBSERVATION_BOUNDS: dict[str, tuple[float, float]] = {
    "paper": (0.0, 2.0),
    "centered": (-20.0, 20.0),
}


def get_observation(name: str) -> ObservationFn:
    """The observation function registered as ``name``."""
    if name not in OBSERVATIONS:
        raise ConfigError(
            f"unknown observation {name!r}; valid observations: {', '.join(sorted(OBSERVATIONS))}"
        )
    return OBSERVATIONS[name]
