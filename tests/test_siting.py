"""--hubs auto:N: parsing, determinism, limits, and the comparison with random placements."""

import statistics

import pytest

from v2gctl.engine import FeederEngine
from v2gctl.errors import ConfigError
from v2gctl.hubs import parse_hub_spec
from v2gctl.resources import resolve_feeder
from v2gctl.simulation import DaySimulator, Scenario, site_scenario_hubs
from v2gctl.siting import auto_hub_count, candidate_buses, random_placements, site_hubs

SITE = {"peak_load_multiplier": 1.5, "p_max_kw": 500.0, "q_max_kvar": 400.0, "vminpu": 0.9}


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


def _one_hub_effects(master, lam):
    """Per candidate, solved for real: (shortfall below 1.0 pu, own bus voltage rise)."""
    engine = FeederEngine(master)
    buses = candidate_buses(engine)
    engine.add_hubs(buses)
    engine.set_load_multiplier(lam)
    idle = engine.solve()
    effects = {}
    for i, bus in enumerate(buses):
        p = [500.0 if j == i else 0.0 for j in range(len(buses))]
        q = [400.0 if j == i else 0.0 for j in range(len(buses))]
        engine.set_hub_setpoints(p, q)
        v = engine.solve()
        own = engine.node_indices(bus)
        effects[bus] = ((1.0 - v).clip(min=0).sum(), (v[own] - idle[own]).mean())
    return effects


def test_first_hub_goes_where_one_hub_raises_the_low_voltages_most(ieee34_master):
    """Greedy's first pick is the single best bus: check it against every candidate's day-peak
    shortfall, solved for real (not the linear estimate)."""
    chosen = site_hubs(ieee34_master, 1, **SITE).buses[0]
    shortfall = {bus: s for bus, (s, _) in _one_hub_effects(ieee34_master, 1.5).items()}
    assert shortfall[chosen] == pytest.approx(min(shortfall.values()), rel=1e-3)


def test_on_a_light_day_the_weakest_bus_goes_first(ieee34_master):
    """No node below 1.0 pu (shortfall 0 everywhere): the largest own-bus rise wins the tie."""
    effects = _one_hub_effects(ieee34_master, 0.05)
    assert max(s for s, _ in effects.values()) == 0.0
    chosen = site_hubs(ieee34_master, 1, **{**SITE, "peak_load_multiplier": 0.05}).buses[0]
    rise = {bus: r for bus, (_, r) in effects.items()}
    assert rise[chosen] == pytest.approx(max(rise.values()), rel=1e-3)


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
def test_auto_8_beats_the_median_of_20_random_placements_with_droop():
    """IEEE 123, the mild day scaled to peak λ 2.1, droop, no EV limits (as measured by
    benchmarks/siting_vs_random.py).

    On the shipped days at scale 1 every placement ties (mild: 0 h; aggressive: 14 to 15 h).
    """

    def hours(hubs):
        scenario = Scenario(
            feeder="ieee123", profile="mild", hubs=hubs, ev_constraints=False, load_scale=1.4
        )
        sim = DaySimulator(scenario)
        return sim.run(sim.make_controller("droop"), name="droop").summary["violation_hours"]

    random_hours = [hours(p) for p in random_placements(resolve_feeder("ieee123"), 8, 20)]
    assert hours(("auto:8",)) < statistics.median(random_hours)


def test_siting_solve_failure_is_one_short_error(ieee34_master, monkeypatch):
    from v2gctl.errors import SolveError

    def diverge(self):
        raise SolveError("power flow did not converge at load multiplier 1.5 with hub setpoints …")

    monkeypatch.setattr(FeederEngine, "solve", diverge)
    with pytest.raises(
        SolveError, match=r"^hub siting: .* peak load multiplier 1\.5 with the hubs"
    ):
        site_hubs(ieee34_master, 2, **SITE)
