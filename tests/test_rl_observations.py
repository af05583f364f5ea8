"""Observation functions: float32, the node layout kept, the centered map onto the band."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from v2gctl.errors import ConfigError
from v2gctl.profiles import load_profile
from v2gctl.rl.observations import (
    FORECAST_HOURS,
    HUB_FEATURES,
    OBSERVATIONS,
    centered_observation,
    get_observation,
)

voltages = arrays(np.float64, st.integers(1, 40), elements=st.floats(0.3, 1.3))


@given(voltages, st.floats(0.1, 4.0))
def test_every_observation_is_float32_and_one_entry_per_node(v, lam):
    """Voltage-only observations: one entry per node; day-fleet adds the hour and 2 per hub,
    day-forecast also λ and participation now and for the coming hours; hub-local is one row
    per hub whatever the node count."""
    p_max, profile = np.array([500.0, 300.0]), load_profile("mild")
    hub_nodes = (np.array([0]), np.arange(v.size))
    for name, fn in OBSERVATIONS.items():
        obs = fn(v, lam, hour=5, fleet=None, p_max_kw=p_max, profile=profile, hub_nodes=hub_nodes)
        assert obs.dtype == np.float32
        if name == "hub-local":
            assert obs.shape == (len(p_max) * len(HUB_FEATURES),)
            continue
        extra = {"day-fleet": 1 + 2 * len(p_max), "day-forecast": 3 + 2 * len(p_max)}
        extra["day-forecast"] += 2 * FORECAST_HOURS
        assert obs.shape == (v.size + extra.get(name, 0),)


def test_centered_maps_the_band_onto_minus_one_to_one():
    assert np.allclose(centered_observation(np.array([0.95, 1.0, 1.05]), 1.0), [-1, 0, 1])


@given(voltages)
def test_centered_preserves_the_order_of_voltages(v):
    obs = centered_observation(v, 1.0)
    order = np.argsort(v, kind="stable")
    assert np.all(np.diff(obs[order]) >= 0)


def test_unknown_observation_names_the_valid_ones():
    with pytest.raises(ConfigError, match="centered, day-fleet, day-forecast, hub-local, paper"):
        get_observation("pixels")
