"""SOH loss: calendar and cycle ageing (Schmalstieg et al. 2014)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from v2gctl.fleet.ageing import calendar_rate, cycle_rate, power_law_step, soh_loss


def test_a_year_on_the_shelf_loses_a_few_percent():
    """Fresh cell, SOC 0.5, 25 C, one year: alpha * 365**0.75 (about 2.6 %)."""
    loss = power_law_step(np.array(0.0), 365.0, calendar_rate(np.array(0.5), 25.0), 0.75)
    assert 0.01 < float(loss) < 0.05


def test_calendar_ageing_grows_with_soc_and_temperature():
    assert calendar_rate(np.array(0.9), 25.0) > calendar_rate(np.array(0.3), 25.0)
    assert calendar_rate(np.array(0.5), 40.0) > calendar_rate(np.array(0.5), 25.0)


def test_deeper_cycles_wear_more():
    assert cycle_rate(np.array(0.5), np.array(0.8)) > cycle_rate(np.array(0.5), np.array(0.1))


@given(st.floats(0.0, 0.2), st.floats(0.0, 50.0), st.floats(0.0, 50.0), st.floats(1e-4, 1e-2))
def test_power_law_steps_add_up(loss0, dx1, dx2, rate):
    """Two steps equal one step of their sum (the virtual-stressor update)."""
    a = power_law_step(np.array(loss0), dx1, np.array(rate), 0.5)
    b = power_law_step(np.array(loss0 + a), dx2, np.array(rate), 0.5)
    both = power_law_step(np.array(loss0), dx1 + dx2, np.array(rate), 0.5)
    assert float(a) >= 0 and float(b) >= 0
    assert float(a + b) == pytest.approx(float(both), rel=1e-9, abs=1e-15)


def test_step_loss_has_both_parts_and_throughput_matters():
    args = dict(capacity_kwh=75.0, dt_h=1.0, temperature_c=25.0)
    idle = soh_loss(np.array(0.025), np.array(0.025), np.array(0.5), np.array(0.0), 0.0, **args)
    busy = soh_loss(np.array(0.025), np.array(0.025), np.array(0.5), np.array(0.5), 30.0, **args)
    assert idle[0] > 0 and idle[1] == 0
    assert busy[1] > 0 and busy[0] == pytest.approx(idle[0])


def test_zero_rate_means_no_wear():
    out = power_law_step(np.array([0.01, 0.01]), 5.0, np.array([0.0, 1e-3]), 0.5)
    assert out[0] == 0.0 and out[1] > 0
