"""The reward functions: the paper's definition, and the mean-aware one that extends it."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from v2gctl.errors import ConfigError
from v2gctl.rl.rewards import (
    energy_aware_reward,
    get_reward,
    mean_aware_reward,
    paper_reward,
    violation_sizes,
)

voltages = arrays(np.float64, st.integers(1, 40), elements=st.floats(0.3, 1.3))


def test_paper_reward_in_band_is_the_bonus():
    assert paper_reward(np.array([0.95, 1.0, 1.05])) == 10.0


def test_paper_reward_sums_each_violation():
    # 0.02 below plus 0.03 above: -100 x 0.05
    assert paper_reward(np.array([0.93, 1.0, 1.08])) == pytest.approx(-5.0)


@given(voltages)
def test_violation_sizes_are_distances_to_the_band(v):
    d = violation_sizes(v)
    assert np.all(d >= 0)
    inside = (v >= 0.95) & (v <= 1.05)
    assert np.all(d[inside] == 0)
    assert np.allclose(d[~inside], np.minimum(np.abs(v - 0.95), np.abs(v - 1.05))[~inside])


@given(voltages)
def test_mean_aware_never_exceeds_paper_and_agrees_when_the_mean_is_in_band(v):
    assert mean_aware_reward(v) <= paper_reward(v) + 1e-12
    if 0.95 <= v.mean() <= 1.05:
        assert mean_aware_reward(v) == pytest.approx(paper_reward(v))


@given(st.floats(0.5, 0.949), st.floats(0.001, 0.04))
def test_raising_every_node_towards_the_band_raises_the_reward(v0, dv):
    low, higher = np.full(10, v0), np.full(10, min(v0 + dv, 0.95))
    for fn in (paper_reward, mean_aware_reward):
        assert fn(higher) >= fn(low)


def test_unknown_reward_names_the_valid_ones():
    with pytest.raises(ConfigError, match="energy_aware, hours, mean_aware, paper"):
        get_reward("nope")


@given(voltages, st.floats(0, 1), st.floats(-1, 1))
def test_energy_aware_charges_active_power_only(v, p, q):
    idle = energy_aware_reward(v, np.zeros((2, 2)))
    assert idle == pytest.approx(mean_aware_reward(v))
    vars_only = energy_aware_reward(v, np.array([[0.0, q], [0.0, q]]))
    assert vars_only == pytest.approx(idle)
    assert energy_aware_reward(v, np.array([[p, q], [-p, q]])) == pytest.approx(idle - 10 * p)
