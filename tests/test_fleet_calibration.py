"""The default fleet reproduces Table I's single-hub "Droop (EV-constr.)" rows (±0.005 pu, ±1 h)."""

from __future__ import annotations

import pytest

from v2gctl.simulation import Scenario, simulate

PAPER = {"mild": (0.972, 0.908, 11), "aggressive": (0.889, 0.807, 17)}


@pytest.mark.parametrize("profile", sorted(PAPER))
def test_droop_with_the_default_fleet_matches_table_one(profile):
    s = simulate(Scenario(profile=profile, hubs=("890",), ev_constraints=True), "droop").summary
    mean, vmin, hours = PAPER[profile]
    assert s["mean"] == pytest.approx(mean, abs=0.005)
    assert s["min"] == pytest.approx(vmin, abs=0.005)
    assert abs(s["violation_hours"] - hours) <= 1
    # The fleet is spent before the 14:00 peak: the day's minimum stays near the baseline's.
    assert s["energy_discharged_kwh"] > 1000
