"""--hubs auto:N: parsing, determinism, limits, and the comparison with random placements."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from v2gctl.controllers.droop import PAPER
from v2gctl.engine import FeederEngine
from v2gctl.errors import ConfigError
from v2gctl.hubs import parse_hub_spec
from v2gctl.metrics import V_MIN
from v2gctl.profiles import load_profile
from v2gctl.resources import resolve_feeder
from v2gctl.simulation import DaySimulator, Scenario, simulate, site_scenario_hubs
from v2gctl.siting import (
    auto_hub_count,
    candidate_buses,
    day_estimate,
    random_placements,
    site_hubs,
)
from v2gctl.siting_vs_random import SitingSetup, compare_with_random

MILD = load_profile("mild")
SITE = {
    "load_multipliers": MILD.load_multiplier,
    "v2g_active": MILD.v2g_active,
    "p_max_kw": 500.0,
    "q_max_kvar": 400.0,
    "vminpu": 0.9,
}


@pytest.mark.parametrize(
    "text, count", [("auto:8", 8), (" AUTO:3 ", 3), ("890", None), ("890,844", None)]
)
def test_auto_hub_count(text, count):
    assert auto_hub_count(text) == count


@pytest.mark.parametrize("text", ["auto:", "auto:x", "auto:0", "auto:-2", "auto:1.5"])
def test_malformed_auto_is_a_config_error(text):
    with pytest.raises(ConfigError, match="auto:N"):
        parse_hub_spec(text)


def test_siting_is_deterministic_and_picks_distinct_primary_three_phase_buses():
    master = resolve_feeder("ieee123")
    first = site_hubs(master, 8, **SITE)
    assert site_hubs(master, 8, **SITE) == first
    assert len(set(first.buses)) == 8
    assert set(first.buses) <= set(candidate_buses(FeederEngine(master)))
    assert first.candidates == 70


def test_siting_refuses_more_hubs_than_candidates():
    with pytest.raises(ConfigError, match=r"auto:71 asks for more hubs than the 70 .* auto:70"):
        site_hubs(resolve_feeder("ieee123"), 71, **SITE)


def test_first_hub_is_the_best_one_hub_droop_day(ieee34_master):
    """Greedy's first pick is the single best bus: check it against every candidate's droop
    day simulated for real (not the linear estimate): fewest violation hours, then the least
    shortfall of the hourly mean below 0.95 pu."""
    chosen = site_hubs(ieee34_master, 1, **SITE).buses[0]
    scores = {}
    for bus in candidate_buses(FeederEngine(ieee34_master)):
        result = simulate(Scenario(hubs=(bus,), ev_constraints=False), "droop")
        means = result.voltage_matrix.mean(axis=1)
        scores[bus] = (result.summary["violation_hours"], np.maximum(V_MIN - means, 0).sum())
    assert scores[chosen] == min(scores.values())


@pytest.fixture(scope="module")
def ieee123_aggressive():
    day = load_profile("aggressive")
    estimate = day_estimate(
        resolve_feeder("ieee123"),
        8,
        **{**SITE, "load_multipliers": day.load_multiplier, "v2g_active": day.v2g_active},
    )
    return estimate, np.asarray(day.v2g_active, bool)


def test_the_day_estimate_matches_the_simulated_droop_day(ieee123_aggressive):
    """The linear model the greedy ranks placements by is within 0.002 pu of the real droop
    day's hourly mean (IEEE 123, aggressive day, two placements)."""
    estimate, active = ieee123_aggressive
    for buses in [estimate.candidates[:8], random_placements(resolve_feeder("ieee123"), 8, 1)[0]]:
        scenario = Scenario(
            feeder="ieee123", profile="aggressive", hubs=tuple(buses), ev_constraints=False
        )
        real = simulate(scenario, "droop").voltage_matrix.mean(axis=1)[active]
        assert np.abs(estimate.placement_means(buses) - real).max() < 2e-3


@settings(max_examples=20, deadline=None)
@given(st.data())
def test_estimated_droop_outputs_are_the_curve_at_their_own_voltages(ieee123_aggressive, data):
    """Each estimated output is the droop curve of the bus voltage that all the outputs
    together produce (a fixed point), within the curve's range."""
    estimate, _ = ieee123_aggressive
    n = len(estimate.candidates)
    hubs = data.draw(st.lists(st.integers(0, n - 1), min_size=1, max_size=12, unique=True))
    sets = np.array([hubs])
    u = estimate.outputs(sets)[:, 0, :]
    m = estimate.mutual[np.ix_(hubs, hubs)]
    v = estimate.idle_bus[:, hubs] + u @ m.T
    assert np.abs(u - PAPER(v)).max() < 1e-5
    assert (np.abs(u) <= 1.0).all()


def test_a_day_without_v2g_hours_sites_the_weakest_buses(ieee34_master):
    """No active hour: every placement's day is the same, so the largest own-bus effect wins."""
    idle_day = {**SITE, "v2g_active": [False] * len(MILD.load_multiplier)}
    estimate = day_estimate(ieee34_master, 1, **idle_day)
    own = dict(zip(estimate.candidates, np.diag(estimate.mutual), strict=True))
    chosen = site_hubs(ieee34_master, 2, **idle_day).buses
    assert len(set(chosen)) == 2 and own[chosen[0]] == max(own.values())


def test_candidates_are_distribution_primary_buses(ieee34_master):
    engine = FeederEngine(ieee34_master)
    candidates = candidate_buses(engine)
    assert "sourcebus" not in candidates and "890" in candidates  # 69 kV out, 4.16 kV in
    assert all(1.0 <= engine.bus_kv_ll(b) <= 35.0 for b in candidates)


def test_scenario_records_the_sited_buses(ieee34_master):
    scenario, siting = site_scenario_hubs(Scenario(hubs=("auto:3",), ev_constraints=False))
    assert scenario.hubs == siting.buses and scenario.hub_siting == "auto:3"
    assert site_scenario_hubs(scenario) == (scenario, None)
    sim = DaySimulator(Scenario(hubs=("auto:3",), ev_constraints=False))
    assert sim.scenario == scenario and len(sim.hubs) == 3


def test_random_placements_are_reproducible_draws_from_the_candidates():
    master = resolve_feeder("ieee123")
    draws = random_placements(master, 8, 5, seed=1)
    assert draws == random_placements(master, 8, 5, seed=1) != random_placements(master, 8, 5)
    candidates = set(candidate_buses(FeederEngine(master)))
    assert all(len(set(d)) == 8 and set(d) <= candidates for d in draws)


@pytest.mark.slow
def test_auto_8_beats_the_median_of_20_random_placements_with_droop(tmp_path):
    """IEEE 123, the mild day scaled to peak λ 2.1, droop, no EV limits, through the sweep
    that benchmarks/siting_vs_random.py and docs/feeders.md run (auto 2 h, random median 8).

    On the shipped days at scale 1 the random median is the floor (mild: 0 h; aggressive:
    14 h, which no placement found beats), so auto:8 ties it there.
    """
    setup = SitingSetup(profiles=("mild",), load_scale=1.4)
    (day,) = compare_with_random(setup, tmp_path, workers=1)
    assert len(day.random["violation_hours"]) == 20
    assert day.sited["violation_hours"] < day.median("violation_hours")
    assert (tmp_path / "siting-vs-random.toml").read_text().count('"auto:8"') == 1


def test_siting_solve_failure_is_one_short_error(ieee34_master, monkeypatch):
    from v2gctl.errors import SolveError

    def diverge(self):
        raise SolveError("power flow did not converge at load multiplier 1.5 with hub setpoints …")

    monkeypatch.setattr(FeederEngine, "solve", diverge)
    with pytest.raises(
        SolveError, match=r"^hub siting: .* at load multiplier 1\.5 with the hubs idle"
    ):
        site_hubs(ieee34_master, 2, **SITE)


@pytest.mark.parametrize(
    "sited, median, word", [(2, 8, "beats"), (14, 14, "ties"), (0, 0, "ties"), (15, 14.5, "loses")]
)
def test_verdict_against_the_random_median(sited, median, word):
    from v2gctl.siting_vs_random import verdict

    assert verdict(sited, median) == word


def test_the_doc_states_a_tie_with_its_evidence():
    from v2gctl.feeders_doc import verdict_cell
    from v2gctl.siting_vs_random import SitingDay, SwapResult

    def day(sited, randoms):
        figures = {"violation_hours": sited, "mean": 1.0, "min": 0.9, "node_min_pu": 0.8}
        return SitingDay("aggressive", 1.0, ("1",), figures, {"violation_hours": randoms})

    swap = SwapResult(496, ("2",), 14.0, None)
    assert verdict_cell(day(14, (14, 14, 15)), swap) == (
        "ties (14 h; best random 14 h; best of 496 one-swap placements 14 h)"
    )
    assert verdict_cell(day(0, (0, 0, 1))) == "ties (0 h: none can do better)"
    assert verdict_cell(day(2, (8, 9, 7))) == "beats (2 vs 8 h)"
    assert verdict_cell(day(9, (8, 8, 7))) == "loses (9 vs 8 h)"
