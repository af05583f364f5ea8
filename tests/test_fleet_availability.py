"""Which EVs are plugged in."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from v2gctl.fleet.availability import plugged_count, plugged_mask, stay_ranks


@given(st.floats(0.0, 1.0), st.integers(1, 500))
def test_count_follows_the_participation_rate(rate, n):
    k = plugged_count(rate, n)
    assert 0 <= k <= n and abs(k - rate * n) <= 0.5


def test_same_seed_same_evs_and_stays_are_contiguous():
    ranks = stay_ranks(np.random.default_rng(3), 2, 40)
    again = stay_ranks(np.random.default_rng(3), 2, 40)
    assert np.array_equal(ranks, again)
    day = [0.85, 0.7, 0.45, 0.45, 0.6, 0.85]
    masks = np.array([plugged_mask(ranks, r) for r in day])  # hours x hubs x EVs
    for hub in range(2):
        for ev in range(40):
            hours = np.flatnonzero(~masks[:, hub, ev])
            if hours.size:  # away for one contiguous block of hours
                assert hours[-1] - hours[0] + 1 == hours.size
    assert masks[2].sum(axis=1).tolist() == [18, 18]
