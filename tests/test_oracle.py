"""The oracle: each hour's SLP (limits, caps), the day plan, and no controller beats it."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from v2gctl.engine import FeederEngine, HubModel
from v2gctl.errors import ConfigError
from v2gctl.optimal.sensitivity import jacobian, solve_at
from v2gctl.optimal.slp import HourLimits, solve_hour, violation
from v2gctl.simulation import DaySimulator, Scenario


@pytest.fixture(scope="module")
def engine(ieee34_master):
    eng = FeederEngine(ieee34_master)
    eng.add_hubs(["890", "844"], HubModel(vminpu=0.9))
    return eng


def _rated(n: int, p: float = 500.0, q: float = 400.0) -> HourLimits:
    return HourLimits(np.full(n, -p), np.full(n, p), np.full(n, q))


def test_jacobian_matches_a_direct_difference(engine):
    engine.set_load_multiplier(1.2)
    x = np.array([100.0, 50.0, 80.0, 0.0])
    v = solve_at(engine, x)
    lim = _rated(2)
    jac = jacobian(engine, x, v, *lim.box())
    dv = solve_at(engine, x + np.array([0.0, 0.0, 0.0, 20.0])) - v
    assert dv == pytest.approx(jac[:, 3] * 20.0, abs=2e-5)
    assert (jac.mean(axis=0) > 0).all()  # injecting P or Q raises the feeder mean


@settings(
    max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    lam=st.floats(0.6, 3.0),
    p=st.floats(50.0, 600.0),
    s_share=st.floats(0.0, 1.0),
    converge=st.booleans(),
)
def test_hour_optimum_is_feasible_and_no_worse_than_idle(engine, lam, p, s_share, converge):
    engine.set_load_multiplier(lam)
    v_idle = solve_at(engine, np.zeros(4))
    cap = np.maximum(1.05, v_idle)
    s_cap = np.array([s_share, 1.0 - s_share]) * 700.0
    lim = HourLimits(
        np.zeros(2), np.full(2, p), np.full(2, 400.0), s_cap=s_cap, eta=0.96, apparent=True
    )
    sol = solve_hour(engine, lim, 0.9503, cap, converge=converge)
    n = 2
    assert (sol.x[:n] >= -1e-9).all() and (sol.x[:n] <= p + 1e-9).all()
    assert (np.abs(sol.x[n:]) <= 400.0 + 1e-9).all()
    assert (np.hypot(sol.x[:n], sol.x[n:]) <= s_cap + 1e-6).all()
    # What is returned is what OpenDSS gives for it (to a few times the power-flow tolerance
    # of 1e-6 pu: a re-solve starts from another point; hypothesis found 1.1e-6), and never
    # worse than doing nothing.
    assert solve_at(engine, sol.x) == pytest.approx(sol.voltages, abs=5e-6)
    assert sol.violation <= violation(v_idle, 0.9503, cap) + 1e-9
    assert sol.voltages.max() <= cap.max() + 1e-4


def test_hour_optimum_reaches_the_target_at_least_energy(engine):
    engine.set_load_multiplier(1.2)
    v_idle = solve_at(engine, np.zeros(4))
    cap = np.maximum(1.05, v_idle)
    sol = solve_hour(engine, _rated(2), 0.9503, cap)
    assert sol.mean >= 0.9503 - 2e-5
    # Vars are free without EVs: a cheaper point (less P) cannot reach the target.
    less = sol.x.copy()
    less[:2] *= 0.9
    if sol.x[:2].sum() > 1.0:
        assert solve_at(engine, less).mean() < sol.mean
    full = solve_at(engine, np.array([500.0, 500.0, 400.0, 400.0])).mean()
    assert sol.mean <= full + 1e-9


def test_unreachable_target_gives_the_hubs_best(engine):
    engine.set_load_multiplier(3.0)
    cap = np.maximum(1.05, solve_at(engine, np.zeros(4)))
    sol = solve_hour(engine, _rated(2), 0.95, cap)
    full = solve_at(engine, np.array([500.0, 500.0, 400.0, 400.0])).mean()
    assert sol.mean == pytest.approx(full, abs=2e-5)


def test_options_are_checked():
    sim = DaySimulator(Scenario(hubs=("890",), ev_constraints=False))
    with pytest.raises(ConfigError, match="objective"):
        sim.make_controller("oracle", {"objective": "fast"})
    with pytest.raises(ConfigError, match="margin"):
        sim.make_controller("oracle", {"margin": "x"})
    with pytest.raises(ConfigError, match="valid options"):
        sim.make_controller("oracle", {"tau": "1"})


@pytest.mark.slow
@pytest.mark.parametrize("ev", [False, True])
def test_oracle_day_beats_droop_and_respects_the_fleet(ev):
    sim = DaySimulator(Scenario(hubs=("890",), profile="mild", ev_constraints=ev))
    droop = sim.run(sim.make_controller("droop"), name="droop").summary
    oracle = sim.make_controller("oracle")
    result = sim.run(oracle, name="oracle")
    s = result.summary
    assert s["violation_hours"] <= droop["violation_hours"]
    assert s["min"] >= droop["min"] - 1e-6
    assert s["node_max_pu"] <= max(1.05, droop["node_max_pu"]) + 1e-4
    # The simulator's own solve agrees with the plan, hour by hour.
    means = result.hourly.groupby("hour").feeder_mean_pu.first().to_numpy()
    assert means == pytest.approx(oracle.plan.means, abs=1e-5)
    assert oracle.resolved_hours == 0
    if ev:  # never asks more than the EVs can give: the supply never scales a request down
        assert (result.hourly["rho"] >= 1 - 1e-9).all()
    # A second day with the same seed reuses the plan and repeats the day.
    again = sim.run(oracle, name="oracle").summary
    assert again["violation_hours"] == s["violation_hours"]
    assert again["min"] == pytest.approx(s["min"], abs=1e-9)


def test_compare_notes_each_gap_to_the_oracle():
    from v2gctl.comparison import ComparisonRow, reference_gaps

    def row(name, ev, hours, vmin):
        return ComparisonRow(name, ev, {"violation_hours": hours, "min": vmin})

    rows = [
        row("droop", False, 5, 0.9446),
        row("oracle", False, 3, 0.9449),
        row("droop", True, 9, 0.9),
    ]
    notes = reference_gaps(rows)
    assert notes == [
        "Droop (no EV): +2 violation h, Min -0.0003 pu vs the oracle "
        "(best possible: 3 h, Min 0.9449)"
    ]


def test_no_hour_to_charge_means_the_charging_plan_is_the_same_day(fresh_planner):
    """The oracle skips its charging planner when no active hour is in the band without the
    hubs (``may_charge``): planned anyway, on a fresh engine, it gives the very same day;
    on a day with such hours it does charge."""
    plans = {}
    for profile in ("aggressive", "mild"):
        sim = DaySimulator(Scenario(profile=profile, ev_constraints=True))
        for charge in (False, True):
            planner = fresh_planner(sim, charge=charge)
            plans[profile, charge] = (planner.may_charge(), planner.plan())
    may, charged = plans["aggressive", True]
    assert not may
    assert np.array_equal(charged.x, plans["aggressive", False][1].x)
    may, charged = plans["mild", True]
    assert may and (charged.x[:, 0] < 0).any()


def test_the_losing_plan_stops_short_and_the_oracle_keeps_the_same_plan(fresh_planner):
    """Given the charging plan as its rival, the plan without charging stops its water level
    where it cannot reach the rival's Min (one day replay here instead of ten) and still
    loses to it, as the full plan does: the oracle's choice is the same."""
    sim = DaySimulator(Scenario(profile="mild", ev_constraints=True))
    charged = fresh_planner(sim, charge=True).plan()
    full = fresh_planner(sim).plan()
    short = fresh_planner(sim).plan(rival=charged)
    hours = list(range(len(full.means)))
    score = {
        name: p.score(0.95, "table", hours)
        for name, p in {"charged": charged, "full": full, "short": short}.items()
    }
    assert score["charged"] <= score["full"] and score["charged"] <= score["short"]
    assert score["short"][0] == score["full"][0]  # the hours are the greedy's, kept
    assert short.simulations < full.simulations


def test_ev_hours_converge_at_scarcity_prices_or_keep_the_capped_slp(monkeypatch, fresh_planner):
    """An EV day's hours are solved to convergence with the hubs priced by scarcity
    (``scarcity=True``), or by the capped SLP rule unpriced (the default, and always with one
    hub); a day without a fleet converges, unpriced (every hub's kWh costs the same there)."""
    from v2gctl.optimal import plan as plan_module

    seen = []
    real = plan_module.solve_hour

    def spy(engine, limits, *a, **k):
        seen.append((k["converge"], limits.price is not None))
        return real(engine, limits, *a, **k)

    monkeypatch.setattr(plan_module, "solve_hour", spy)
    ev_day = DaySimulator(Scenario(hubs=("890", "844"), profile="mild", ev_constraints=True))
    for scarcity, rule in ((True, (True, True)), (False, (False, False))):
        seen.clear()
        fresh_planner(ev_day, scarcity=scarcity).plan()
        assert rule in seen and {c for c, _ in seen} == {rule[0]}
        assert scarcity or not any(priced for _, priced in seen)
    seen.clear()
    DaySimulator(Scenario(profile="mild", ev_constraints=False)).make_controller("oracle").reset()
    assert seen and set(seen) == {(True, False)}
    seen.clear()  # the default: capped, unpriced
    fresh_planner(ev_day).plan()
    assert seen and set(seen) == {(False, False)}
    seen.clear()  # one hub: no other hub to spend first, so no price
    one_hub = DaySimulator(Scenario(profile="mild", ev_constraints=True))
    fresh_planner(one_hub, scarcity=True).plan()
    assert seen and set(seen) == {(False, False)}


def test_planners_share_an_engine_per_scenario_only_inside_a_comparison():
    """Inside ``sharing_planning`` (a ``compare``) every oracle and mpc of one scenario and
    EV setting plans on one engine and memo, another day, EV setting or hub set on its own;
    outside, every controller on its own (a sweep task's row does not depend on the tasks
    its worker ran before)."""
    from v2gctl.optimal.plan import shared_planning, sharing_planning

    def planning(**kw):
        return shared_planning(DaySimulator(Scenario(**kw)).context())

    with sharing_planning():
        first = planning(profile="mild", ev_constraints=False)
        assert planning(profile="mild", ev_constraints=False) is first
        assert planning(profile="mild", ev_constraints=True) is not first
        assert planning(profile="aggressive", ev_constraints=False) is not first
        assert planning(profile="mild", hubs=("890", "844"), ev_constraints=False) is not first
    assert planning(profile="mild", ev_constraints=False) is not first
    assert planning(profile="mild", ev_constraints=False) is not planning(profile="mild")


def test_the_no_ev_oracle_reuses_the_hours_mpc_solved(monkeypatch):
    """In a comparison, after mpc's no-EV day the oracle's no-EV day solves only what mpc
    did not: each hour it only fixes is mpc's own problem from idle (one memo entry), and
    the rows are the oracle's alone run's to the table's digits."""
    from v2gctl.optimal import plan as plan_module

    calls = []
    real = plan_module.solve_hour
    monkeypatch.setattr(plan_module, "solve_hour", lambda *a, **k: calls.append(1) or real(*a, **k))
    sim = DaySimulator(Scenario(profile="mild", ev_constraints=False, seed=3))
    with plan_module.sharing_planning():
        sim.run(sim.make_controller("mpc"), name="mpc")
        calls.clear()
        after_mpc = sim.run(sim.make_controller("oracle"), name="oracle").summary
    shared = len(calls)
    calls.clear()
    alone = sim.run(sim.make_controller("oracle"), name="oracle").summary
    assert len(calls) - shared >= 10  # of 34 here: the 14 hours it fixes
    for key in ("violation_hours", "mean", "min", "max"):
        assert round(after_mpc[key], 4) == round(alone[key], 4)


def test_a_priced_hour_spends_the_cheaper_hub_first(engine):
    """Stage 2 weighs each hub's kWh by its price (EV days): the same least violation, and
    the expensive hub gives no more than the same hour unpriced, the cheap one no less."""
    engine.set_load_multiplier(1.6)
    cap = np.maximum(1.05, solve_at(engine, np.zeros(4)))
    ev = {"s_cap": np.full(2, 700.0), "eta": 0.96, "apparent": True}
    lim = HourLimits(np.zeros(2), np.full(2, 500.0), np.full(2, 400.0), **ev)
    plain = solve_hour(engine, lim, 0.9503, cap)
    battery = lambda sol: np.hypot(sol.x[:2], sol.x[2:])  # noqa: E731
    for expensive in (0, 1):
        price = np.ones(2)
        price[expensive] = 20.0
        priced = HourLimits(lim.p_lo, lim.p_hi, lim.q_max, **ev, price=price)
        sol = solve_hour(engine, priced, 0.9503, cap)
        assert sol.violation <= plain.violation + 1e-6
        assert battery(sol)[expensive] <= battery(plain)[expensive] + 1e-3
        assert battery(sol)[1 - expensive] >= battery(plain)[1 - expensive] - 1e-3
        assert sol.cost == pytest.approx(price @ battery(sol) / 0.96)


def test_scarcity_prices_the_hubs_by_the_energy_they_have_left():
    """A hub whose EVs could serve every asking hour at full rating costs 1; the less energy
    a hub holds against what is asked, the more its kWh cost; no hour asking, no price."""
    from types import SimpleNamespace

    from v2gctl.fleet.config import FleetConfig
    from v2gctl.optimal.plan import MAX_PRICE, scarcity_price

    cfg = FleetConfig()
    view = SimpleNamespace(mean_soc=np.array([0.9, 0.5, 0.3, 0.2, 0.1]))
    rating = np.full(5, 500.0), np.full(5, 400.0)
    price = scarcity_price(cfg, view, *rating, asking=8)
    assert np.all(np.diff(price) >= 0) and price[1] > price[0]
    assert price[-1] == MAX_PRICE  # nothing left above soc_min
    assert np.all(scarcity_price(cfg, view, *rating, asking=1)[:3] == 1.0)
    full = scarcity_price(cfg, view, *rating, asking=30)
    assert full[0] / full[1] == pytest.approx((0.5 - 0.2) / (0.9 - 0.2))


def test_the_scarcity_oracle_is_no_worse_than_its_capped_unpriced_plan(fresh_planner):
    """The scarcity price is a heuristic: with ``scarcity=yes`` the oracle also plans an EV
    day by the capped rule unpriced (its default plan) and keeps the better, so its day
    never scores worse than that plan on the table's order (hours, Min, energy); here it
    scores better."""
    sim = DaySimulator(Scenario(hubs=("890", "844"), profile="aggressive", seed=0))
    priced = sim.make_controller("oracle", {"scarcity": "yes"})
    priced.reset(0)
    capped = fresh_planner(sim).plan()
    hours = list(range(len(capped.means)))
    key = (0.95, "table", hours)
    assert priced.plan.score(*key) <= capped.score(*key)
    default = sim.make_controller("oracle")
    default.reset(0)
    assert priced.plan.score(*key) < default.plan.score(*key)


@pytest.mark.parametrize("controller", ["oracle", "mpc"])
def test_the_scarcity_option_is_yes_or_no(controller):
    sim = DaySimulator(Scenario(hubs=("890", "844"), profile="mild"))
    with pytest.raises(ConfigError, match="scarcity='maybe' is not valid; valid: yes, no"):
        sim.make_controller(controller, {"scarcity": "maybe"})
    assert sim.make_controller(controller, {"scarcity": "yes"}).scarcity
    assert not sim.make_controller(controller).scarcity
