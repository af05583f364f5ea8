"""FleetSupply: the HubSupply the simulation uses with --ev-constraints."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from v2gctl.fleet import FleetConfig, FleetSupply, make_fleet_supply
from v2gctl.fleet.battery import stored_kwh
from v2gctl.fleet.supply import HOURLY_COLUMNS
from v2gctl.hubs import Hub

HUBS = (Hub("890"), Hub("844", 300.0, 200.0))
SMALL = FleetConfig(evs_per_hub=12)
request = st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0))
hour = st.tuples(st.floats(0.0, 1.0), st.lists(request, min_size=2, max_size=2))


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10_000), st.lists(hour, min_size=1, max_size=24),
       st.sampled_from(["battery", "inverter"]))  # fmt: skip
def test_a_random_day_keeps_every_invariant(seed, hours, mode):
    cfg = FleetConfig(evs_per_hub=12, reactive_power=mode, driving_kw=5.0)
    supply = FleetSupply(cfg, HUBS, seed)
    p_max = np.array([h.p_max_kw for h in HUBS])
    q_max = np.array([h.q_max_kvar for h in HUBS])
    for h, (participation, reqs) in enumerate(hours):
        supply.start_hour(h, participation, 1.0)
        a = np.array(reqs)
        p_req, q_req = a[:, 0] * p_max * 1.5, a[:, 1] * q_max * 1.5  # also beyond the rating
        first = supply.limit(p_req, q_req)
        again = supply.limit(p_req, q_req)  # pure: same answer, no state change
        assert np.array_equal(first.p_kw, again.p_kw) and np.array_equal(first.rho, again.rho)
        d = first
        assert np.all((d.rho >= 0) & (d.rho <= 1))
        assert np.all(np.abs(d.p_kw) <= np.minimum(np.abs(p_req), p_max) + 1e-9)
        assert np.all(np.abs(d.q_kvar) <= np.minimum(np.abs(q_req), q_max) + 1e-9)
        before = stored_kwh(cfg, supply.soc, supply.soh).sum(axis=1)
        plugged, soc0 = supply.plugged.copy(), supply.soc.copy()
        avail_dis, avail_ch = supply.p_dis_avail.copy(), supply.p_ch_avail.copy()
        soh_used = supply.soh.copy()
        supply.commit(d, 1.0)
        cols = {key: values[-1] for key, values in supply.hourly_columns().items()}
        after = stored_kwh(cfg, supply.soc, soh_used).sum(axis=1)
        # Energy balance: stored energy change = V2G out - in + driving, to 1e-9 relative.
        moved = cols["energy_out_kwh"] - cols["energy_in_kwh"] + cols["driving_kwh"]
        assert np.allclose(before - after, moved, rtol=1e-9, atol=1e-9 * before.max())
        # Battery energy against grid energy and efficiency.
        out_grid = np.clip(d.p_kw, 0, None)
        in_grid = np.clip(-d.p_kw, 0, None)
        assert np.all(cols["energy_out_kwh"] * cfg.discharge_efficiency >= out_grid - 1e-9)
        assert np.allclose(cols["energy_in_kwh"], cfg.charge_efficiency * in_grid)
        # Delivered within the fleet's capability.
        assert np.all(cols["energy_out_kwh"] <= avail_dis + 1e-9)
        assert np.all(cols["energy_in_kwh"] <= avail_ch + 1e-9)
        # SOC bounds: V2G keeps plugged EVs in [soc_min, soc_max] (or where they were).
        lo = np.minimum(soc0, cfg.soc_min) - 1e-12
        hi = np.maximum(soc0, cfg.soc_max) + 1e-12
        assert np.all(((supply.soc >= lo) & (supply.soc <= hi)) | ~plugged)
        assert np.all(supply.soc >= min(cfg.soc_floor, soc0.min()) - 1e-12)
        assert np.all(supply.soc <= 1.0)
        assert np.all(cols["soh_loss"] > 0)


def test_no_request_no_energy_and_summary_keys():
    supply = make_fleet_supply("default", HUBS, seed=1)
    supply.start_hour(6, 0.85, 1.0)
    view = supply.view()
    assert view.plugged_in.tolist() == [136, 136]
    assert np.all(view.p_discharge_avail_kw > 1000)
    supply.commit(supply.limit(np.zeros(2), np.zeros(2)), 1.0)
    cols = supply.hourly_columns()
    assert list(cols) == list(HOURLY_COLUMNS)
    for key in ("rho", "ev_plugged", "fleet_mean_soc", "p_avail_kw", "energy_out_kwh",
                "energy_in_kwh", "soh_loss", "p_sup_kw", "q_sup_kvar"):  # fmt: skip
        assert cols[key].shape == (1, 2)
    assert cols["energy_out_kwh"].tolist() == [[0.0, 0.0]]
    summary = supply.summary()
    for key in ("energy_discharged_kwh", "energy_charged_kwh", "end_mean_soc", "soh_loss"):
        assert key in summary
    assert summary["soh_loss"] > 0  # calendar ageing


def test_reset_is_reproducible_and_seed_dependent():
    a, b, c = (FleetSupply(SMALL, HUBS, s) for s in (4, 4, 5))
    assert np.array_equal(a.soc, b.soc) and np.array_equal(a.ranks, b.ranks)
    assert not np.array_equal(a.soc, c.soc)
    assert np.all((a.soc >= 0.2) & (a.soc <= 0.9))


def test_wear_accumulates_over_days():
    supply = FleetSupply(SMALL, HUBS[:1], 0)
    losses = []
    for _ in range(3):
        supply.next_day()
        for h in range(24):
            supply.start_hour(h, 0.6, 1.0)
            ask = 500.0 if h < 12 else -500.0
            supply.commit(supply.limit(np.array([ask]), np.array([0.0])), 1.0)
        losses.append(supply.summary()["soh_loss"])
    assert all(x > 0 for x in losses)
    assert supply.soh.mean() < 0.95 - sum(losses) * 0.99


def test_cli_simulate_with_ev_constraints(tmp_path):
    from v2gctl.cli import main

    result = CliRunner().invoke(
        main,
        ["simulate", "--controller", "none", "--format", "json", "--output", str(tmp_path / "r")],
    )
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output)["summary"]
    assert summary["energy_discharged_kwh"] == 0.0 and summary["evs"] == 160
    assert summary["mean"] == pytest.approx(0.9634, abs=1e-3)  # idle hubs: the baseline


def test_soc_moves_only_where_energy_moves():
    """Outside the window nobody moves; in it, with no V2G, only the absent EVs drive."""
    supply = FleetSupply(FleetConfig(evs_per_hub=40, driving_kw=8.0), HUBS, seed=3)
    zeros = np.zeros(2)
    soc0 = supply.soc.copy()
    supply.start_hour(0, 0.0, 1.0)
    supply.commit(supply.limit(zeros, zeros), 1.0)
    assert np.array_equal(supply.soc, soc0)  # bit for bit, not just to rounding
    supply.start_hour(1, 0.5, 1.0)
    plugged, soh0 = supply.plugged.copy(), supply.soh.copy()
    supply.commit(supply.limit(zeros, zeros), 1.0)
    assert np.array_equal(supply.soc[plugged], soc0[plugged])
    assert np.all(supply.soc[~plugged] < soc0[~plugged])
    assert np.all(supply.soh < soh0)  # calendar ageing never stops
    cols = supply.hourly_columns()
    assert cols["driving_kwh"][0].tolist() == [0.0, 0.0] and np.all(cols["driving_kwh"][1] > 0)


def test_hourly_columns_add_up_to_the_summary():
    supply = FleetSupply(SMALL, HUBS, seed=2)
    for h, ask in enumerate([0.0, 300.0, -200.0, 500.0, 0.0, -500.0]):
        supply.start_hour(h, 0.7, 1.0)
        supply.commit(supply.limit(np.full(2, ask), np.full(2, 0.3 * ask)), 1.0)
    cols, summary = supply.hourly_columns(), supply.summary()
    assert all(values.shape == (6, 2) for values in cols.values())
    # Equal hubs' means add up to the fleet mean; SOH loss hour by hour to the day's.
    n = SMALL.evs_per_hub
    assert cols["soh_loss"].mean(axis=1).sum() == pytest.approx(summary["soh_loss"], rel=1e-9)
    assert cols["energy_out_kwh"].sum() == pytest.approx(summary["energy_discharged_kwh"], abs=1e-6)
    assert cols["energy_in_kwh"].sum() == pytest.approx(summary["energy_charged_kwh"], abs=1e-6)
    assert np.allclose(cols["fleet_mean_soc"][-1], supply.soc.sum(axis=1) / n)
    assert np.allclose(cols["fleet_mean_soh"][-1], supply.soh.sum(axis=1) / n)
