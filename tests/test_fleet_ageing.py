"""SOH loss: calendar and cycle ageing (Schmalstieg et al. 2014)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from v2gctl.fleet.ageing import (
    CAL_P,
    CYC_P,
    REF_CELL_AH,
    AgeingState,
    calendar_rate,
    cycle_rate,
    power_law_step,
    soh_loss,
)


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


@given(st.floats(0.0, 0.1), st.floats(0.05, 0.95), st.integers(1, 48), st.sampled_from([0.25, 1.0]))
def test_hourly_state_steps_give_the_closed_form_calendar_loss(q0, soc, steps, dt_h):
    """n steps at a constant SOC age like one power law: (q0**(4/3) + alpha**(4/3) t)**0.75."""
    state = AgeingState.from_losses(np.array([q0]), np.array([0.0]))
    for _ in range(steps):
        state.advance(np.array([soc]), None, None, capacity_kwh=75.0, dt_h=dt_h, t_c=25.0)
    alpha = float(calendar_rate(np.array(soc), 25.0))
    days = steps * dt_h / 24.0
    expected = (q0 ** (4 / 3) + alpha ** (4 / 3) * days) ** 0.75
    assert float(state.losses()[0, 0]) == pytest.approx(expected, rel=1e-12, abs=1e-18)
    if q0 == 0:
        assert float(state.losses()[0, 0]) == pytest.approx(alpha * days**0.75, rel=1e-12)


@given(st.floats(0.0, 0.1), st.floats(0.1, 0.9), st.floats(0.0, 0.8),
       st.lists(st.floats(0.0, 60.0), min_size=1, max_size=24))  # fmt: skip
def test_cycle_state_adds_throughput_in_quadrature(q0, soc, dod, kwh):
    """beta * sqrt(Ah) with a constant beta: q = sqrt(q0**2 + beta**2 * total Ah)."""
    state = AgeingState.from_losses(np.array([0.0]), np.array([q0]))
    for e in kwh:
        state.advance(np.array([soc]), np.array([dod]), np.array([e]),
                      capacity_kwh=75.0, dt_h=1.0, t_c=25.0)  # fmt: skip
    beta = float(cycle_rate(np.array(soc), np.array(dod)))
    ah = sum(kwh) / 75.0 * REF_CELL_AH
    expected = (q0**2 + beta**2 * ah) ** 0.5
    assert float(state.losses()[1, 0]) == pytest.approx(expected, rel=1e-12, abs=1e-18)


@given(st.floats(1e-6, 0.2), st.floats(0.0, 10.0), st.floats(1e-5, 1e-2),
       st.sampled_from([CAL_P, CYC_P]))  # fmt: skip
def test_the_closed_form_is_the_virtual_stressor_update(loss, dx, rate, p):
    """BLAST-Lite's update: solve loss = rate * x**p for x, advance x by dx, re-evaluate."""
    virtual = rate * ((loss / rate) ** (1 / p) + dx) ** p - loss
    ours = float(power_law_step(np.array(loss), dx, np.array(rate), p))
    assert ours == pytest.approx(virtual, rel=1e-9, abs=1e-15)


def test_soh_is_one_minus_both_losses():
    state = AgeingState.from_losses(np.array([0.02, 0.03]), np.array([0.03, 0.0]))
    assert state.soh() == pytest.approx([0.95, 0.97], rel=1e-15)
