"""mpc: options, what it may know (not the seed, not the future), its stand-in fleet, and
how it does against droop and the oracle."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from v2gctl.cli import main
from v2gctl.controllers.base import Controller, Observation
from v2gctl.errors import ConfigError
from v2gctl.fleet import load_fleet
from v2gctl.fleet.battery import stored_kwh
from v2gctl.optimal.forecast import advanced, observed_participation, observed_supply, prior_soc
from v2gctl.profiles import DayProfile, parse_profile
from v2gctl.simulation import DaySimulator, Scenario


class Recorder(Controller):
    """Idle, but keeps every observation (what a controller is shown)."""

    def __init__(self, context, **options):
        super().__init__(context, **options)
        self.seen: list[Observation] = []

    def act(self, observation):
        self.seen.append(observation)
        return np.zeros((self.context.n_hubs, 2))


@pytest.mark.parametrize(
    "options, needle",
    [
        ({"hour_kwh": "-1"}, "hour_kwh='-1'"),
        ({"hour_kwh": "lots"}, "hour_kwh='lots'"),
        ({"objective": "nope"}, "objective='nope'"),
        ({"charge": "maybe"}, "charge='maybe'"),
        ({"horizon": "3"}, "no option 'horizon'"),
    ],
)
def test_bad_options_are_config_errors(options, needle):
    sim = DaySimulator(Scenario())
    with pytest.raises(ConfigError, match=needle.replace("(", r"\(")):
        sim.make_controller("mpc", options)


@pytest.mark.parametrize("option", ["hour_kwh=-1", "objective=nope"])
def test_bad_options_on_the_command_line_are_one_line_exit_2(option, tmp_path):
    args = ["simulate", "--controller", "mpc", "--option", option, "--output", str(tmp_path / "o")]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 2, result.output
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("v2gctl: error: mpc option"), result.stderr
    assert not (tmp_path / "o").exists()


def _with_future(profile: DayProfile, after: int, factor: float) -> DayProfile:
    lam = profile.load_multiplier.copy()
    lam[after + 1 :] *= factor
    return DayProfile("other", lam, profile.participation, profile.v2g_active, profile.source)


def test_the_first_action_depends_only_on_the_forecast_and_the_past():
    """Two actual days that agree up to the first V2G hour and differ after it (and two
    fleet seeds in the context) give mpc the same first action; the oracle, which reads the
    actual day, acts differently: the check can fail."""
    sim = DaySimulator(Scenario(profile="aggressive"))
    first = int(np.flatnonzero(sim.profile.v2g_active)[0])
    day_a = sim.profile
    day_b = _with_future(day_a, first, 0.3)  # a much lighter rest of the day
    seen = []
    for day in (day_a, day_b):
        sim.actual_day = lambda seed=None, day=day: day  # type: ignore[method-assign]
        recorder = Recorder(sim.context())
        sim.run(recorder)
        seen.append(recorder.seen[0])
    obs_a, obs_b = seen
    assert obs_a.hour == obs_b.hour == first
    assert np.array_equal(obs_a.node_voltages_pu, obs_b.node_voltages_pu)  # the same past
    actions = []
    for day, seed, obs in ((day_a, 0, obs_a), (day_b, 99, obs_b)):
        extras = {"actual_day": lambda s, day=day: day}
        ctx = dataclasses.replace(sim.context(), seed=seed, extras=extras)
        mpc = sim.make_controller("mpc")
        mpc.context = ctx
        mpc.reset(seed)
        actions.append(mpc.act(obs))
    assert np.array_equal(actions[0], actions[1])
    oracle = []
    for day, obs in ((day_a, obs_a), (day_b, obs_b)):
        sim.actual_day = lambda seed=None, day=day: day  # type: ignore[method-assign]
        ctl = sim.make_controller("oracle", {"charge": "no"})
        ctl.reset(0)
        oracle.append(ctl.act(obs))
    assert not np.allclose(oracle[0], oracle[1])


def test_the_stand_in_fleet_shows_what_was_observed():
    """Built from a real fleet's view at several hours, the stand-in plugs in the same EVs and
    has the mean SOC observed (to 0.05: an absent EV cannot go below empty when the plugged-in
    ones must be fuller than the mean to show their capability); its discharge capability is
    the observed one where that says more than the mean SOC (absent EVs drove their packs
    down), never below it."""
    sim = DaySimulator(Scenario(hubs=("890", "844")))
    recorder = Recorder(sim.context())
    sim.run(recorder)
    cfg = load_fleet("default")

    def shown(view, mean_too=True):
        stand_in = observed_supply(cfg, sim.hubs, view)
        if mean_too:
            assert stand_in.soc.mean(axis=1) == pytest.approx(view.mean_soc, abs=0.05)
        stand_in.start_hour(0, observed_participation(view, cfg.evs_per_hub), 1.0)
        got = stand_in.view()
        assert np.array_equal(got.plugged_in, view.plugged_in)
        return got.p_discharge_avail_kw

    for obs in recorder.seen[::4]:
        assert (shown(obs.fleet) >= obs.fleet.p_discharge_avail_kw * (1 - 1e-9)).all()
    late = recorder.seen[-3].fleet
    drained = dataclasses.replace(late, mean_soc=np.full(2, 0.21))  # the absent EVs near empty
    assert shown(drained, mean_too=False) == pytest.approx(late.p_discharge_avail_kw, rel=0.01)


@settings(max_examples=25, deadline=None)
@given(st.integers(1, 400))
def test_the_prior_spreads_the_file_range_over_every_group_of_lowest_ranks(n):
    """The prior: the file's initial SOC range at evenly spaced quantiles, and the m lowest
    ranks (the EVs that stay longest) centred to within 1.5/m of the range (a random group of
    m is off by about 0.3/sqrt(m))."""
    cfg = load_fleet("default")
    soc = prior_soc(cfg, (2, n))
    assert np.array_equal(soc[0], soc[1])
    u = (soc[0] - cfg.soc_initial_min) / (cfg.soc_initial_max - cfg.soc_initial_min)
    assert np.allclose(np.sort(u), (np.arange(n) + 0.5) / n)
    m = np.arange(1, n + 1)
    assert (np.abs(np.cumsum(u) / m - 0.5) <= 1.5 / m).all()


def _plugged_kwh(supply) -> np.ndarray:
    """Energy above ``soc_min`` in each hub's plugged-in EVs (what V2G can take), kWh."""
    cfg = supply.cfg
    usable = stored_kwh(cfg, supply.soc, supply.soh) - stored_kwh(cfg, cfg.soc_min, supply.soh)
    return np.where(supply.plugged, np.maximum(usable, 0.0), 0.0).sum(axis=1)


def test_the_tracked_stand_in_follows_the_fleet_it_cannot_see():
    """Moved on hour by hour by the setpoints applied, and shifted to show each hour's view,
    the stand-in's usable energy stays within 15 % of the real fleet's (where there is some
    to speak of) and nearer to it than a stand-in rebuilt from each hour's view alone."""
    sim = DaySimulator(Scenario(hubs=("890", "844"), profile="aggressive", seed=1))
    cfg, truth, views = load_fleet("default"), [], []

    class Steady(Controller):
        """Discharges at 40 % of the rating with 30 % vars every hour (a day to observe)."""

        def act(self, observation):
            truth.append(_plugged_kwh(sim.supply))
            views.append(observation)
            return np.tile([0.4, 0.3], (2, 1))

    hourly = sim.run(Steady(sim.context())).hourly
    applied = np.hstack([hourly[c].to_numpy().reshape(24, 2) for c in ("p_sup_kw", "q_sup_kvar")])
    stand_in, errors = None, {"tracked": 0.0, "rebuilt": 0.0}
    for obs, true in zip(views, truth, strict=True):
        share = observed_participation(obs.fleet, cfg.evs_per_hub)
        tracked = observed_supply(cfg, sim.hubs, obs.fleet, stand_in)
        for name, supply in (("tracked", tracked), ("rebuilt", None)):
            supply = supply or observed_supply(cfg, sim.hubs, obs.fleet)
            supply.start_hour(obs.hour, share, 1.0)
            shown = supply.view()
            assert shown.p_discharge_avail_kw == pytest.approx(
                obs.fleet.p_discharge_avail_kw, rel=1e-6, abs=1e-6
            )
            assert shown.mean_soc == pytest.approx(obs.fleet.mean_soc, abs=1e-6)
            errors[name] += float(np.abs(_plugged_kwh(supply) - true).sum())
            if name == "tracked":
                some = true > 300
                assert _plugged_kwh(supply)[some] == pytest.approx(true[some], rel=0.15)
        stand_in = advanced(tracked, obs.hour, share, applied[obs.hour])
    assert errors["tracked"] < errors["rebuilt"], errors


def test_charging_keeps_an_hour_in_the_band():
    """The planner's charge step: P <= 0, no vars, within the fleet's charge capability, and
    OpenDSS's hourly mean stays at or above the floor."""
    from v2gctl.optimal.forecast import planning_engine
    from v2gctl.optimal.plan import DayPlanner
    from v2gctl.optimal.sensitivity import solve_at

    sim = DaySimulator(Scenario())
    ctx = sim.context()
    planner = DayPlanner(
        planning_engine(ctx), sim.profile, sim.p_max, sim.q_max, lambda: sim.supply, charge=True
    )
    sim.supply.reset(0)
    for hour in (6, 7, 22):
        sim.supply.start_hour(hour, float(sim.profile.participation[hour]), 1.0)
        floor = 0.9503
        x = planner.charge(hour, sim.supply, floor)
        assert (x[:1] <= 0).all() and (x[1:] == 0).all()
        assert -x[0] <= sim.supply.view().p_charge_avail_kw[0] / 0.96 + 1e-6
        planner.engine.set_load_multiplier(float(sim.profile.load_multiplier[hour]))
        assert solve_at(planner.engine, x).mean() >= floor
    assert x[0] < 0  # an evening hour in the band does charge


def test_a_charge_the_feeder_cannot_carry_is_halved_not_fatal(monkeypatch):
    """A full charge without a power-flow solution (as on IEEE 8500 with 20 hubs) makes the
    planner try half, not fail the day: the result still keeps the hour in the band."""
    from v2gctl.errors import SolveError
    from v2gctl.optimal import plan as plan_module
    from v2gctl.optimal.forecast import planning_engine
    from v2gctl.optimal.plan import DayPlanner

    sim = DaySimulator(Scenario())
    planner = DayPlanner(
        planning_engine(sim.context()), sim.profile, sim.p_max, sim.q_max, lambda: sim.supply
    )
    sim.supply.reset(0)
    hour, floor = 22, 0.9503
    sim.supply.start_hour(hour, float(sim.profile.participation[hour]), 1.0)
    full = sim.supply.limit(-planner.p_max, np.zeros(1)).p_kw[0]
    real, tried = plan_module.solve_at, []

    def collapsing(engine, x):
        tried.append(x[0])
        if x[0] < 0.6 * full:  # more than 60 % of the full charge (full < 0)
            raise SolveError("power flow did not converge (test)")
        return real(engine, x)

    monkeypatch.setattr(plan_module, "solve_at", collapsing)
    x = planner.charge(hour, sim.supply, floor)
    charges = [p for p in tried if p != 0]  # the idle solve goes through solve_at too
    assert charges[:2] == [full, 0.5 * full]
    assert 0.5 * full <= x[0] < 0
    planner.engine.set_load_multiplier(float(sim.profile.load_multiplier[hour]))
    assert real(planner.engine, x).mean() >= floor


EVENING = """hour,load_multiplier,participation,v2g_active
""" + "\n".join(
    f"{h},{lam},{part},{int(6 <= h <= 22)}"
    for h, (lam, part) in enumerate(
        zip(
            # A residential day: low at midday, the peak at 18-21 h.
            [0.5, 0.4, 0.35, 0.35, 0.4, 0.5, 0.7, 0.9, 0.9, 0.8, 0.75, 0.75, 0.75, 0.75,
             0.8, 0.9, 1.1, 1.3, 1.5, 1.55, 1.5, 1.3, 1.0, 0.7],
            # Commuters away at midday: few EVs plugged in 8-16 h.
            [0] * 6 + [0.9, 0.8, 0.3, 0.15, 0.15, 0.15, 0.15, 0.15, 0.15, 0.2, 0.3,
                       0.6, 0.85, 0.9, 0.9, 0.9, 0.9, 0],
            strict=True,
        )
    )
)  # fmt: skip


@pytest.mark.slow
def test_mpc_beats_droop_on_an_evening_peak_with_commuters_away(tmp_path):
    path = tmp_path / "evening.csv"
    path.write_text(EVENING + "\n")
    parse_profile(path.read_text())  # a valid profile
    sim = DaySimulator(Scenario(profile=str(path), hubs=("890",), load_noise=0.05))
    hours = {}
    for name in ("none", "droop", "mpc"):
        hours[name] = sim.run(sim.make_controller(name)).summary["violation_hours"]
    assert hours["none"] > 0  # the day has something to fix
    assert hours["mpc"] <= hours["droop"], hours


@pytest.mark.slow
def test_the_oracle_charging_is_no_worse_than_without_and_than_mpc():
    sim = DaySimulator(Scenario(profile="mild", load_noise=0.05, seed=1))
    got = {}
    for label, name, options in (
        ("oracle", "oracle", {}),
        ("no charge", "oracle", {"charge": "no"}),
        ("mpc", "mpc", {}),
    ):
        got[label] = sim.run(sim.make_controller(name, options)).summary["violation_hours"]
    assert got["oracle"] <= got["no charge"], got
    assert got["oracle"] <= got["mpc"], got


@pytest.mark.parametrize("profile", ["mild", "aggressive"])
def test_the_greedy_stops_early_without_changing_the_first_hour(profile, fresh_planner):
    """mpc uses only the first hour of each plan: a planner that stops the greedy once that
    hour cannot change (``first_hour_only``) gives it exactly the setpoints of the whole
    plan, in fewer simulated days."""
    sim = DaySimulator(Scenario(profile=profile, hubs=("890", "844")))
    saved = 0
    for first in (6, 12, 17, 20):
        got = []
        for only in (True, False):
            planner = fresh_planner(
                sim,
                objective="hours",
                charge=True,
                first_hour=first,
                first_hour_only=only,
                level_steps=6,
                protect_fixed=True,
            )
            plan = planner.plan()
            got.append((plan.x[first], plan.simulations))
        assert np.array_equal(got[0][0], got[1][0])
        saved += got[1][1] - got[0][1]
    assert saved > 0


def test_a_planning_failure_names_the_hour_it_plans(monkeypatch, fresh_planner):
    """The oracle plans the whole day before hour 0: its solve errors say which hour."""
    from v2gctl.errors import SolveError
    from v2gctl.optimal import plan as plan_module

    planner = fresh_planner(DaySimulator(Scenario()))

    def failing(engine, x):
        raise SolveError("power flow did not converge (test)")

    monkeypatch.setattr(plan_module, "solve_at", failing)
    with pytest.raises(SolveError, match=rf"^planning hour {planner.first_hour}: power flow"):
        planner.simulate({})
