"""The paper's hub allocation (S_req, P_fleet, rho) and the SOH-ordered split."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from v2gctl.fleet import FleetConfig
from v2gctl.fleet.allocation import battery_power_kw, hub_dispatch, split_over_evs

PAPER = FleetConfig()
INVERTER = FleetConfig(reactive_power="inverter")
P_MAX, Q_MAX = np.array([500.0]), np.array([400.0])
kw = st.floats(-800.0, 800.0)
avail = st.floats(0.0, 2000.0)


@given(kw, kw, avail, avail, st.sampled_from([PAPER, INVERTER]))
def test_delivery_is_feasible(p_req, q_req, dis, ch, cfg):
    p, q, rho = hub_dispatch(cfg, np.array([p_req]), np.array([q_req]), P_MAX, Q_MAX,
                             np.array([dis]), np.array([ch]))  # fmt: skip
    assert 0.0 <= rho[0] <= 1.0
    assert abs(p[0]) <= min(abs(p_req), 500.0) + 1e-9 and abs(q[0]) <= min(abs(q_req), 400) + 1e-9
    assert p[0] * p_req >= 0 and q[0] * q_req >= 0  # never the opposite direction
    bat = battery_power_kw(cfg, p, q)[0]
    assert -ch * (1 + 1e-12) - 1e-9 <= bat <= dis * (1 + 1e-12) + 1e-9


def test_the_papers_formula():
    """S_req = 500, P_fleet = 500/0.96, rho = P_avail/P_fleet, both P and Q scaled."""
    p, q, rho = hub_dispatch(PAPER, np.array([300.0]), np.array([400.0]), P_MAX, Q_MAX,
                             np.array([260.0]), np.array([0.0]))  # fmt: skip
    assert np.isclose(rho[0], 260.0 / (500.0 / 0.96))
    assert np.isclose(p[0], rho[0] * 300.0) and np.isclose(q[0], rho[0] * 400.0)
    assert np.isclose(battery_power_kw(PAPER, p, q)[0], 260.0)  # Q costs battery power


def test_inverter_mode_gives_vars_without_battery():
    p, q, rho = hub_dispatch(INVERTER, np.array([0.0]), np.array([400.0]), P_MAX, Q_MAX,
                             np.array([0.0]), np.array([0.0]))  # fmt: skip
    assert q[0] == 400.0 and rho[0] == 1.0 and battery_power_kw(INVERTER, p, q)[0] == 0.0


def test_charging_absorbs_eta_times_grid_power():
    p, q, rho = hub_dispatch(PAPER, np.array([-200.0]), np.array([0.0]), P_MAX, Q_MAX,
                             np.array([0.0]), np.array([1000.0]))  # fmt: skip
    assert p[0] == -200.0 and rho[0] == 1.0
    assert np.isclose(battery_power_kw(PAPER, p, q)[0], -0.96 * 200.0)


caps = arrays(float, (2, 6), elements=st.floats(0.0, 40.0))


@given(st.floats(-300.0, 300.0), caps, caps, arrays(float, (2, 6), elements=st.floats(0, 1)))
def test_split_meets_the_hub_power_within_each_ev(p_hub, cap_dis, cap_ch, soc):
    soh = np.full((2, 6), 0.95)
    p = np.array([p_hub, -p_hub])
    share = split_over_evs(p, cap_dis, cap_ch, soc, soh)
    cap = np.where((p >= 0)[:, None], cap_dis, cap_ch)
    assert np.all(np.abs(share) <= cap + 1e-12)
    assert np.all(share * p[:, None] >= 0)
    expected = np.sign(p) * np.minimum(np.abs(p), cap.sum(axis=1))
    assert np.allclose(share.sum(axis=1), expected, rtol=1e-12, atol=1e-9)


def test_healthier_batteries_go_first():
    soh = np.array([[0.80, 0.99, 0.90]])
    share = split_over_evs(np.array([50.0]), np.full((1, 3), 30.0), np.zeros((1, 3)),
                           np.full((1, 3), 0.5), soh)  # fmt: skip
    assert share.tolist() == [[0.0, 30.0, 20.0]]
