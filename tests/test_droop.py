"""Droop Volt-Var / Volt-Watt: curves, options, the closed loop, the paper's rows, InvControl."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from v2gctl.controllers.base import ControllerContext, Observation
from v2gctl.controllers.droop import PAPER, PRESETS, CoordinatedDroop, Curve, Droop
from v2gctl.errors import ConfigError
from v2gctl.hubs import PAPER_FIVE_HUBS as PAPER_FIVE
from v2gctl.hubs import Hub
from v2gctl.invcontrol import flat_profile, volt_var_reference
from v2gctl.simulation import DaySimulator, Scenario


def _context(n_hubs: int = 2) -> ControllerContext:
    # Hub h owns nodes 3h..3h+2 of a 3 * n_hubs + 1 node feeder.
    return ControllerContext(
        hubs=tuple(Hub(f"b{h}") for h in range(n_hubs)),
        node_names=tuple(f"n{i}" for i in range(3 * n_hubs + 1)),
        hub_node_indices=tuple(np.arange(3 * h, 3 * h + 3) for h in range(n_hubs)),
        feeder="unused.dss",
    )


def _obs(v: list[float], n_hubs: int = 2) -> Observation:
    v_arr = np.array(v)
    hub_v = np.array([v_arr[3 * h : 3 * h + 3].mean() for h in range(n_hubs)])
    return Observation(hour=12, load_multiplier=1.0, node_voltages_pu=v_arr, hub_voltages_pu=hub_v)


# -- curves -------------------------------------------------------------------------------------
def test_paper_curve_deadband_and_saturation():
    v = np.array([0.80, 0.90, 0.94, 0.98, 1.00, 1.02, 1.06, 1.10, 1.20])
    assert PAPER(v) == pytest.approx([1, 1, 0.5, 0, 0, 0, -0.5, -1, -1])


def test_ieee1547_presets():
    assert PRESETS["ieee1547-b"](np.array([0.92, 0.95, 1.0, 1.08])) == pytest.approx(
        [0.44, 0.22, 0.0, -0.44]
    )
    assert PRESETS["ieee1547-a"](np.array([0.90, 0.95, 1.0, 1.05, 1.10])) == pytest.approx(
        [0.25, 0.125, 0.0, -0.125, -0.25]
    )


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("0.9:1", "at least two"),
        ("0.9:1,abc", "'abc'"),
        ("0.9:1,0.98", "'0.98'"),
        ("0.9:1,0.98:2", "0.98:2.0 is outside"),
        ("0.98:0,0.9:1", "voltages must increase"),
        ("0.9:0,1.1:1", "must not increase"),
        ("0.9:1,0.9:0.5", "repeated voltage"),
        ("0.9:nan,1.1:-1", "outside"),
    ],
)
def test_bad_curves_are_config_errors(text, fragment):
    with pytest.raises(ConfigError, match="vv curve") as info:
        Curve.parse(text, what="vv curve")
    assert fragment in str(info.value)


_points = st.lists(
    st.tuples(st.floats(0.5, 1.5), st.floats(-1.0, 1.0)), min_size=2, max_size=6
).map(
    lambda pts: list(
        zip(
            sorted({round(v, 4) for v, _ in pts}),
            sorted((round(y, 4) for _, y in pts), reverse=True),
            strict=False,
        )
    )
)


@given(_points.filter(lambda p: len(p) >= 2), st.lists(st.floats(0.3, 1.7), min_size=2))
def test_any_valid_curve_is_bounded_non_increasing_and_round_trips(points, volts):
    curve = Curve.from_points(points)
    v = np.sort(np.array(volts))
    y = curve(v)
    assert np.all(np.abs(y) <= 1.0)
    assert np.all(np.diff(y) <= 1e-12)  # inject at low voltage, absorb at high
    assert Curve.parse(curve.text()) == curve


# -- options --------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("options", "fragment"),
    [
        ({"curve": "ieee1547-c"}, "curve='ieee1547-c' is not valid; valid: paper, ieee1547-a"),
        ({"mode": "var"}, "mode='var' is not valid; valid: volt-var-volt-watt"),
        ({"signal": "remote"}, "signal='remote' is not valid; valid: local-mean"),
        ({"loop": "half"}, "loop='half' is not valid; valid: closed, open"),
        ({"damping": "0"}, "damping='0' must be a number in (0, 1]"),
        ({"damping": "fast"}, "damping='fast' must be a number"),
        ({"tolerance": "1"}, "tolerance='1' must be a number in (0, 0.1]"),
        ({"gain": "2"}, "no option 'gain'; valid options: curve, vv, vw"),
    ],
)
def test_bad_options_name_the_value_and_what_is_valid(options, fragment):
    with pytest.raises(ConfigError) as info:
        Droop(_context(), **options)
    assert fragment in str(info.value)


def test_act_local_mean_is_the_default_and_each_signal_reads_its_voltage():
    # hub 0 phases 0.90 / 0.94 / 0.98 (mean 0.94, min 0.90); hub 1 at 1.00; feeder min 0.86.
    obs = _obs([0.90, 0.94, 0.98, 1.0, 1.0, 1.0, 0.86])
    local = Droop(_context()).act(obs)
    assert local == pytest.approx(np.array([[0.5, 0.5], [0.0, 0.0]]))
    assert Droop(_context(), signal="local-min").act(obs)[0] == pytest.approx([1.0, 1.0])
    assert CoordinatedDroop(_context()).act(obs) == pytest.approx(np.ones((2, 2)))
    feeder_mean = float(np.mean(obs.node_voltages_pu))
    expected = PAPER(np.array([feeder_mean]))[0]
    assert Droop(_context(), signal="feeder-mean").act(obs) == pytest.approx(expected)


def test_modes_and_explicit_curves():
    obs = _obs([0.94] * 6 + [0.94])
    vv_only = Droop(_context(), mode="volt-var").act(obs)
    assert vv_only[:, 0] == pytest.approx(0.0) and vv_only[:, 1] == pytest.approx(0.5)
    vw_only = Droop(_context(), mode="volt-watt").act(obs)
    assert vw_only[:, 0] == pytest.approx(0.5) and vw_only[:, 1] == pytest.approx(0.0)
    custom = Droop(_context(), curve="ieee1547-b", vw="0.9:0.2,1.1:0.2").act(obs)
    assert custom[:, 0] == pytest.approx(0.2)
    assert custom[:, 1] == pytest.approx(PRESETS["ieee1547-b"](np.array([0.94]))[0])
    assert Droop(_context(), loop="open").closed_loop is False
    assert Droop(_context()).closed_loop is True


# -- on the feeder ------------------------------------------------------------------------------
def _day(hubs, profile, controller="droop", options=None, vminpu=0.9):
    scenario = Scenario(profile=profile, hubs=hubs, ev_constraints=False, hub_vminpu=vminpu)
    sim = DaySimulator(scenario)
    return sim.run(sim.make_controller(controller, options), name=controller)


@pytest.fixture(scope="module")
def days():
    runs = {}
    for hubs in (("890",), PAPER_FIVE):
        for profile in ("mild", "aggressive"):
            for controller in ("droop", "droop-coord"):
                runs[len(hubs), profile, controller] = _day(hubs, profile, controller)
    return runs


def test_every_active_hour_settles_on_the_curve_and_idle_hours_stay_idle(days):
    for (n_hubs, profile, controller), result in days.items():
        h = result.hourly
        assert result.summary["unsettled_hours"] == 0, (n_hubs, profile, controller)
        active = h[h["v2g_active"]]
        assert (active["inner_iterations"] >= 1).all()
        assert (h.loc[~h["v2g_active"], ["a_p", "a_q", "p_grid_kw"]].abs() < 1e-9).all().all()
        if controller == "droop":
            # Fixed point: the settled request is the curve at the voltage it produced.
            on_curve = PAPER(active["hub_voltage_pu"].to_numpy())
            assert active["a_q"].to_numpy() == pytest.approx(on_curve, abs=1e-3)
            assert active["a_p"].to_numpy() == pytest.approx(on_curve, abs=1e-3)


@pytest.mark.parametrize(
    ("profile", "paper"),
    [("mild", (0.987, 0.943, 1.048, 6)), ("aggressive", (0.898, 0.821, 1.017, 17))],
)
def test_single_hub_matches_table_one(days, profile, paper):
    s = days[1, profile, "droop"].summary
    assert s["mean"] == pytest.approx(paper[0], abs=0.005)
    assert s["min"] == pytest.approx(paper[1], abs=0.005)
    assert s["max"] == pytest.approx(paper[2], abs=0.005)
    assert abs(s["violation_hours"] - paper[3]) <= 1


def test_five_hubs(days):
    assert days[5, "mild", "droop"].summary["violation_hours"] == 0
    assert days[5, "mild", "droop-coord"].summary["violation_hours"] == 0
    local = days[5, "aggressive", "droop"].summary
    # A plain local droop on this feeder and day (FACTS.md: .958 / .922 / 12 h).
    assert local["violation_hours"] <= 12 and local["mean"] >= 0.955
    coord = days[5, "aggressive", "droop-coord"].summary
    assert coord["violation_hours"] < local["violation_hours"]
    assert coord["mean"] > local["mean"]


# -- OpenDSS's own InvControl as an independent reference --------------------------------------
@pytest.mark.parametrize(
    ("lam", "options", "p_kw"),
    [
        # Volt-Var only (P = 0), on the slope of the curve.
        (0.8, {"mode": "volt-var"}, 0.0),
        # The paper's peak λ with the hub's P request held at its rating (a flat Volt-Watt
        # "curve"), as the PVSystem at full irradiance: the voltage lands just above saturation.
        (1.5, {"vw": "0.5:1,1.5:1"}, 500.0),
    ],
)
def test_volt_var_agrees_with_opendss_invcontrol(ieee34_master, tmp_path, lam, options, p_kw):
    p_ref, q_ref, v_ref = volt_var_reference(ieee34_master, lam, p_kw)
    profile = flat_profile(tmp_path / "flat.csv", lam)
    result = _day(("890",), str(profile), options=options)
    row = result.hourly.iloc[0]
    assert 0 < q_ref < 400  # on the sloped part, not saturated
    # Both models fall back to constant impedance on a phase below vminpu 0.9 alike.
    assert row["p_grid_kw"] == pytest.approx(p_ref, rel=0.01, abs=1.0)
    assert row["q_grid_kvar"] == pytest.approx(q_ref, rel=0.01)
    assert row["hub_voltage_pu"] == pytest.approx(v_ref, rel=0.01)
