"""Battery voltage model, exact SOC step and power capability."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from v2gctl.fleet import FleetConfig
from v2gctl.fleet.battery import capability_kw, pack_ocv, soc_after, stored_kwh

CFG = FleetConfig()
socs = st.floats(0.0, 1.0)
sohs = st.floats(0.5, 1.0)


@given(socs, sohs, st.floats(-200.0, 200.0))
def test_soc_step_moves_exactly_the_energy_taken(soc, soh, e_out):
    e_out = min(e_out, float(stored_kwh(CFG, soc, soh)))  # cannot take more than is stored
    new = soc_after(CFG, np.array([soc]), np.array([soh]), np.array([e_out]))
    change = float(stored_kwh(CFG, soc, soh) - stored_kwh(CFG, new, soh)[0])
    assert abs(change - e_out) <= 1e-9 * max(1.0, abs(e_out))


@given(socs, sohs, st.floats(0.0, 100.0))
def test_soc_step_is_the_papers_law_with_the_mean_voltage(soc, soh, p_kw):
    """SOC' = SOC + I*dt/(C*SOH), I = P/V, V the mean OCV over the step (discharging)."""
    e = min(p_kw, float(stored_kwh(CFG, soc, soh)))
    new = soc_after(CFG, np.array([soc]), np.array([soh]), np.array([e]))[0]
    v_mean = float(pack_ocv(CFG, 0.5 * (soc + new)))
    current = -e * 1000 / v_mean  # A, negative discharging, over one hour
    assert abs(new - (soc + current / (CFG.capacity_ah * soh))) < 1e-9


@given(socs, sohs, st.floats(0.1, 4.0))
def test_capability_is_bounded_by_c_rate_and_energy(soc, soh, dt):
    p_dis, p_ch = (float(x) for x in capability_kw(CFG, np.array(soc), np.array(soh), dt))
    i_max = CFG.c_rate * CFG.capacity_ah * soh
    v_max = CFG.cells_series * CFG.cell_v_max
    assert 0.0 <= p_dis <= i_max * float(pack_ocv(CFG, soc)) / 1000 + 1e-12
    assert 0.0 <= p_ch <= i_max * v_max / 1000 + 1e-12
    e_dis = float(stored_kwh(CFG, soc, soh) - stored_kwh(CFG, CFG.soc_min, soh))
    e_ch = float(stored_kwh(CFG, CFG.soc_max, soh) - stored_kwh(CFG, soc, soh))
    assert p_dis * dt <= max(e_dis, 0.0) + 1e-9
    assert p_ch * dt <= max(e_ch, 0.0) + 1e-9


def test_voltage_limit_derates_near_empty_and_full():
    wide = FleetConfig(soc_min=0.0, soc_max=1.0)
    soc = np.array([0.01, 0.5, 0.99])
    p_dis, p_ch = capability_kw(wide, soc, np.full(3, 0.95), 0.01)  # short step: no energy limit
    assert p_dis[0] < 0.5 * p_dis[1]
    assert p_ch[2] < 0.6 * p_ch[1]
    full_rate = wide.c_rate * wide.capacity_kwh * 0.95
    assert 0.9 * full_rate < p_dis[1] < 1.1 * full_rate  # mid SOC: the C-rate decides


def test_healthier_batteries_can_do_more():
    p_new, _ = capability_kw(CFG, np.array([0.8, 0.8]), np.array([1.0, 0.7]), 0.1)
    assert p_new[0] > p_new[1]


def test_capability_is_the_same_for_one_pack_and_for_a_fleet():
    """0-d, 1-d and stacked inputs give the same numbers (the row constants fit every shape)."""
    soc = np.array([[0.2, 0.5, 1.0], [0.95, 0.05, 0.7]])
    soh = np.full_like(soc, 0.9)
    fleet = np.stack(capability_kw(CFG, soc, soh, 1.0))
    for idx in np.ndindex(soc.shape):
        one = np.stack(capability_kw(CFG, soc[idx], soh[idx], 1.0))
        row = np.stack(capability_kw(CFG, soc[idx[0]], soh[idx[0]], 1.0))[:, idx[1]]
        assert np.array_equal(one, fleet[(slice(None), *idx)])
        assert np.array_equal(row, one)
    assert fleet[1, 0, 2] == 0.0 and fleet[1, 1, 0] == 0.0  # full: no charging
